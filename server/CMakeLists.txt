# The render server: a core library (everything but main) linked by the binary and the tests.

# The built-in default scene is scenes/default.json, compiled in so `frameless render` needs no files.
set(builtin_scene_json ${PROJECT_SOURCE_DIR}/scenes/default.json)
set(builtin_scene_cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_scene.cpp)
add_custom_command(
  OUTPUT ${builtin_scene_cpp}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${builtin_scene_json} -DOUTPUT=${builtin_scene_cpp}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/formats/embed_scene.cmake
  DEPENDS ${builtin_scene_json} ${CMAKE_CURRENT_SOURCE_DIR}/formats/embed_scene.cmake
  COMMENT "Embedding the built-in scene")

add_library(frameless_core STATIC
  util/log.cpp
  util/json_reader.cpp
  util/spelling.cpp
  util/input_file.cpp
  util/stderr_capture.cpp
  util/isolated_call.cpp
  util/progress.cpp
  embree/device.cpp
  embree/isa.cpp
  embree/packet_width.cpp
  scene/camera.cpp
  scene/camera_path.cpp
  scene/scene.cpp
  scene/scene_catalog.cpp
  formats/scene_file.cpp
  formats/mesh_file.cpp
  formats/guarded_io.cpp
  formats/model_file.cpp
  formats/model_materials.cpp
  formats/model_scene.cpp
  scene/emitter_light.cpp
  formats/ply_header.cpp
  scene/mesh_generators.cpp
  scene/sphere_set.cpp
  scene/sphere_groups.cpp
  scene/sphere_order.cpp
  scene/crack_spheres.cpp
  scene/scene_budget.cpp
  scene/dynamic_objects.cpp
  scene/mesh_silhouette.cpp
  scene/penumbra_scene.cpp
  scene/bezier_patch.cpp
  scene/spline_geometry.cpp
  scene/scalar_volume.cpp
  scene/isosurface.cpp
  scene/nurbs.cpp
  formats/bpt_file.cpp
  ${builtin_scene_cpp}
  shading/material.cpp
  shading/perlin_noise.cpp
  shading/texture.cpp
  render/whitted.cpp
  render/still.cpp
  render/packet_tracer.cpp
  render/shadows.cpp
  engine/hilbert.cpp
  engine/pixel_partition.cpp
  engine/job_queue.cpp
  engine/camera_mailbox.cpp
  engine/framebuffer.cpp
  engine/view_controls.cpp
  engine/scheduler.cpp
  engine/reprojection.cpp
  engine/frameless_scheduler.cpp
  engine/warp_pacer.cpp
  engine/sample_priority.cpp
  engine/sync_scheduler.cpp
  engine/view.cpp
  engine/engine.cpp
  bench/bench.cpp
  bench/memory_latency.cpp
  net/tiles.cpp
  net/delta.cpp
  net/geometry_codec.cpp
  net/delta_stream.cpp
  net/link_estimator.cpp
  net/delivery_policy.cpp
  net/protocol.cpp
  net/metrics.cpp
  net/session.cpp
  net/view_builder.cpp
  net/still_renderer.cpp
  net/static_files.cpp
  net/access_policy.cpp
  net/connection_slots.cpp
  image/image.cpp
  image/image_codec_loader.cpp
  cluster/wire.cpp
)
# The group test's square roots vectorise only when they need not set errno (their argument is
# never negative there).
set_source_files_properties(scene/sphere_groups.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
target_include_directories(frameless_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(frameless_core
  PUBLIC embree glm::glm nlohmann_json::nlohmann_json fmt::fmt Threads::Threads frameless_flags
  PRIVATE ${CMAKE_DL_LIBS} assimp::assimp PkgConfig::zstd PkgConfig::turbojpeg frameless_warnings)
add_dependencies(frameless_core frameless_image_codec)  # whatever links the core opens the codec

# The image codec (image/image_codec.h): a module beside the binaries, opened on the first image
# read or written, so OpenImageIO's 260 libraries load only into processes that touch an image.
add_library(frameless_image_codec MODULE image/image_codec.cpp image/image.cpp util/stderr_capture.cpp)
set_target_properties(frameless_image_codec PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_include_directories(frameless_image_codec PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(frameless_image_codec
  PRIVATE OpenImageIO::OpenImageIO glm::glm fmt::fmt frameless_flags frameless_warnings)

# Beast is header-only and slow to compile: the files that use it (the server, its WebSocket and
# HTTP connections and its listener) are a library of their own.
add_library(frameless_net STATIC
  net/server.cpp
  net/websocket_connection.cpp
  net/http_connection.cpp
  net/listener.cpp
)
target_link_libraries(frameless_net PUBLIC frameless_core Boost::headers PRIVATE frameless_warnings)

# The MPI job's links (serve --mpi): only the binary links Open MPI, never the tests' sanitizer builds.
add_library(frameless_cluster STATIC
  cluster/mpi_job.cpp
  cluster/send_queue.cpp
  cluster/ticket_window.cpp
  cluster/front_link.cpp
  cluster/replica_link.cpp
)
target_link_libraries(frameless_cluster PUBLIC frameless_core MPI::MPI_CXX PRIVATE frameless_warnings)

add_executable(frameless
  cmd/main.cpp
  cmd/machine_options.cpp
  cmd/scene_argument.cpp
  cmd/render_command.cpp
  cmd/bench_command.cpp
  cmd/serve_command.cpp
)
target_link_libraries(frameless PRIVATE frameless_core frameless_net frameless_cluster CLI11::CLI11 frameless_warnings)
target_compile_definitions(frameless PRIVATE FRAMELESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             FRAMELESS_VERSION="${PROJECT_VERSION}")

add_executable(frameless_tests
  embree/ray_packet_test.cpp
  util/oct_normal_test.cpp
  util/json_reader_test.cpp
  util/isolated_call_test.cpp
  util/progress_test.cpp
  bench/memory_latency_test.cpp
  scene/camera_test.cpp
  scene/scene_test.cpp
  formats/scene_file_test.cpp
  formats/model_file_test.cpp
  formats/ply_header_test.cpp
  shading/fresnel_test.cpp
  shading/ambient_test.cpp
  shading/texture_test.cpp
  render/whitted_test.cpp
  render/shadows_test.cpp
  render/still_test.cpp
  engine/hilbert_test.cpp
  engine/pixel_partition_test.cpp
  engine/job_queue_test.cpp
  engine/engine_test.cpp
  engine/camera_mailbox_test.cpp
  engine/reprojection_test.cpp
  engine/warp_pacer_test.cpp
  engine/sample_priority_test.cpp
  engine/render_slots_test.cpp
  cluster/wire_test.cpp
  scene/dynamic_objects_test.cpp
  scene/spline_test.cpp
  scene/isosurface_test.cpp
  scene/crack_spheres_test.cpp
  scene/sphere_groups_test.cpp
  scene/sphere_order_test.cpp
  net/protocol_vectors_test.cpp
  net/delta_stream_test.cpp
  net/geometry_codec_test.cpp
  net/link_estimator_test.cpp
  net/delivery_policy_test.cpp
  net/session_test.cpp
  net/still_renderer_test.cpp
  image/image_codec_test.cpp
  net/access_policy_test.cpp
  net/static_files_test.cpp
  net/connection_limits_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/regression/image_regression_test.cpp
)
target_link_libraries(frameless_tests PRIVATE frameless_core GTest::gtest_main frameless_warnings)
target_compile_definitions(frameless_tests PRIVATE
  FRAMELESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  FRAMELESS_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
include(GoogleTest)
gtest_discover_tests(frameless_tests DISCOVERY_TIMEOUT 60)

# The tests that read files back through OpenImageIO itself, apart: linked into the unit tests,
# its libraries would load into each of their processes (ctest starts one a test).
add_executable(frameless_image_tests image/image_test.cpp)
target_link_libraries(frameless_image_tests PRIVATE frameless_core GTest::gtest_main OpenImageIO::OpenImageIO frameless_warnings)
gtest_discover_tests(frameless_image_tests DISCOVERY_TIMEOUT 60)

# libFuzzer targets (make fuzz): each links the core with the fuzzer's main.
if(FRAMELESS_FUZZ)
  foreach(target fuzz_client_message fuzz_delta fuzz_scene fuzz_cluster_wire)
    add_executable(${target} fuzz/${target}.cpp)
    target_link_libraries(${target} PRIVATE frameless_core frameless_warnings)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
