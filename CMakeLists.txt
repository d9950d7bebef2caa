cmake_minimum_required(VERSION 3.25)
project(frameless VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(FRAMELESS_TSAN "Build with ThreadSanitizer" OFF)
option(FRAMELESS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FRAMELESS_FUZZ "Build the libFuzzer targets (clang; implies coverage instrumentation)" OFF)

find_package(Threads REQUIRED)
find_package(embree 3 REQUIRED CONFIG)
find_package(glm REQUIRED CONFIG)
find_package(OpenImageIO REQUIRED CONFIG)
find_package(nlohmann_json 3 REQUIRED CONFIG)
find_package(assimp REQUIRED CONFIG)
find_package(GTest REQUIRED CONFIG)
find_package(fmt REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
# One session across machines (serve --mpi): Debian's Open MPI (its C API, through the C++ compiler).
set(MPI_CXX_SKIP_MPICXX ON)  # the C API only: no libmpi_cxx
find_package(MPI REQUIRED COMPONENTS CXX)
pkg_check_modules(zstd REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(turbojpeg REQUIRED IMPORTED_TARGET libturbojpeg)

# Debian's OpenImageIO target names /usr/include/opencv4, which only libopencv-dev provides and
# which we do not use: drop it rather than pull in OpenCV.
foreach(prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(dirs OpenImageIO::OpenImageIO ${prop})
  if(dirs)
    list(FILTER dirs EXCLUDE REGEX "opencv4")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${prop} "${dirs}")
  endif()
endforeach()

# Warnings and flags as interface targets, so every target states what it uses.
add_library(frameless_warnings INTERFACE)
target_compile_options(frameless_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-missing-field-initializers)

add_library(frameless_flags INTERFACE)
target_compile_definitions(frameless_flags INTERFACE GLM_FORCE_XYZW_ONLY)
# No errno from math functions (nothing reads it): std::sqrt becomes one instruction instead of
# one behind a branch to libm for negative inputs, in every pixel's ray and normal. The same bits.
target_compile_options(frameless_flags INTERFACE -fno-math-errno)
if(FRAMELESS_TSAN)
  target_compile_options(frameless_flags INTERFACE -fsanitize=thread -g -O1)
  target_link_options(frameless_flags INTERFACE -fsanitize=thread)
endif()
if(FRAMELESS_SANITIZE)
  # Any undefined behaviour stops the program: a finding, not a warning scrolled past.
  set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_compile_options(frameless_flags INTERFACE ${sanitizers} -g)
  target_link_options(frameless_flags INTERFACE ${sanitizers})
endif()
if(FRAMELESS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FRAMELESS_FUZZ needs clang (libFuzzer): CXX=clang++")
  endif()
  target_compile_options(frameless_flags INTERFACE -fsanitize=fuzzer-no-link)
endif()

enable_testing()
add_subdirectory(server)
