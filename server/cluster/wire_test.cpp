#include "cluster/wire.h"

#include <gtest/gtest.h>

#include <cmath>

namespace frameless::cluster {
namespace {

ControlMessage view_message() {
  ControlMessage m;
  m.op = ControlOp::view;
  m.view = 7;
  m.scene_index = 2;
  m.scene_name = "knot";
  m.config.mode = engine::Mode::sync;
  m.config.width = 321;
  m.config.height = 123;
  m.config.chunk_size = 64;
  m.config.seed = 99;
  m.config.rest_when_converged = false;
  m.config.clock_start = 12.5f;
  m.config.settings.blend_alpha = 0.25f;
  m.config.settings.jitter = true;
  m.config.settings.shading = Shading::eyelight;
  m.config.settings.isovalues[1] = 0.75f;
  m.config.camera = {{{1, 2, 3}, {0, 1, 0}, {0, 0, 1}, 30.0f}, 41};
  m.camera_version = 86;
  m.pinned_time = 3.25f;
  m.ticket_slot = 17;
  return m;
}

TEST(ClusterWire, AViewMessageRoundTrips) {
  const ControlMessage m = decode_control(encode_control(view_message()));
  EXPECT_EQ(m.op, ControlOp::view);
  EXPECT_EQ(m.view, 7u);
  EXPECT_EQ(m.scene_index, 2u);
  EXPECT_EQ(m.scene_name, "knot");
  EXPECT_EQ(m.config.mode, engine::Mode::sync);
  EXPECT_EQ(m.config.width, 321);
  EXPECT_EQ(m.config.height, 123);
  EXPECT_EQ(m.config.chunk_size, 64);
  EXPECT_EQ(m.config.seed, 99u);
  EXPECT_FALSE(m.config.rest_when_converged);
  EXPECT_EQ(m.config.clock_start, 12.5f);
  EXPECT_EQ(m.config.settings.blend_alpha, 0.25f);
  EXPECT_TRUE(m.config.settings.jitter);
  EXPECT_EQ(m.config.settings.shading, Shading::eyelight);
  EXPECT_TRUE(std::isnan(m.config.settings.isovalues[0])) << "an unset isovalue stays unset";
  EXPECT_EQ(m.config.settings.isovalues[1], 0.75f);
  EXPECT_EQ(m.config.camera.spec.eye, glm::vec3(1, 2, 3));
  EXPECT_EQ(m.config.camera.spec.fov_degrees, 30.0f);
  EXPECT_EQ(m.config.camera.sequence, 41u);
  EXPECT_EQ(m.camera_version, 86u);
  ASSERT_TRUE(m.pinned_time);
  EXPECT_EQ(*m.pinned_time, 3.25f);
  EXPECT_EQ(m.ticket_slot, 17u);
}

TEST(ClusterWire, EveryOtherControlMessageRoundTrips) {
  ControlMessage m = view_message();
  for (ControlOp op : {ControlOp::remove, ControlOp::camera, ControlOp::settings, ControlOp::clock, ControlOp::frame,
                       ControlOp::stop}) {
    m.op = op;
    m.frame = 1234567;
    m.frame_time = 9.5f;
    const ControlMessage back = decode_control(encode_control(m));
    EXPECT_EQ(back.op, op);
    EXPECT_EQ(back.view, 7u);
    if (op == ControlOp::camera || op == ControlOp::frame) {
      EXPECT_EQ(back.config.camera.spec.look_at, glm::vec3(0, 1, 0));
      EXPECT_EQ(back.camera_version, 86u);
    }
    if (op == ControlOp::settings || op == ControlOp::frame) {
      EXPECT_EQ(back.config.settings.blend_alpha, 0.25f);
    }
    if (op == ControlOp::frame) {
      EXPECT_EQ(back.frame, 1234567u);
      EXPECT_EQ(back.frame_time, 9.5f);
    }
    if (op == ControlOp::clock) {
      EXPECT_EQ(back.pinned_time.value_or(-1), 3.25f);
    }
  }
  m.op = ControlOp::clock;
  m.pinned_time.reset();
  EXPECT_FALSE(decode_control(encode_control(m)).pinned_time) << "a running clock";
}

TEST(ClusterWire, BadControlMessagesAreWireErrors) {
  for (const char* text : {"", "{", "[]", "{\"op\": \"view\"}", "{\"op\": \"dance\", \"view\": 1}",
                           "{\"op\": \"camera\", \"view\": 1, \"camera\": {\"eye\": [0,0,0], \"look_at\": [0,0,0], "
                           "\"up\": [0,1,0], \"fov\": 45, \"sequence\": 1}, \"camera_version\": 2}",
                           "{\"op\": \"camera\", \"view\": -1}",
                           // Numbers out of their members' ranges (the fuzzer's find: a double
                           // past uint64_t was converted, which is undefined), or not integers.
                           "{\"op\": \"view\", \"view\": 7777777777777777777777777777777777777777770}",
                           "{\"op\": \"remove\", \"view\": 1.5}",
                           "{\"op\": \"clock\", \"view\": 1, \"pinned\": 1e300}"})
    EXPECT_THROW(decode_control(text), WireError) << text;
  std::string text = encode_control(view_message());
  const std::string wide = std::string(text).replace(text.find("\"width\":321"), 11, "\"width\":99999");
  EXPECT_THROW(decode_control(wide), WireError) << "a size no View may have";
  const std::string alpha = std::string(text).replace(text.find("\"alpha\":0.25"), 12, "\"alpha\":0.0");
  EXPECT_THROW(decode_control(alpha), WireError) << "a blend factor outside (0, 1]";
}

ChunkBatch chunk_batch() {
  ChunkBatch b;
  b.view = 3;
  b.work = {1000, 1000, 400, 20};
  for (uint32_t c = 0; c < 3; ++c) {
    ChunkBatch::Chunk& chunk = b.chunks.emplace_back();
    chunk.index = 10 + c;
    chunk.oldest_camera = 5;
    chunk.newest_camera = 6 + c;
    for (uint32_t i = 0; i < 4 + c; ++i) chunk.pixels.push_back({0xff000000u | i, {1.5f, -2.0f, float(c)}, 1, i, 77});
  }
  return b;
}

TEST(ClusterWire, ChunkJobAndRemovalBatchesRoundTrip) {
  const std::vector<uint8_t> bytes = encode_batch(chunk_batch());
  ASSERT_EQ(batch_kind(bytes), BatchKind::chunks);
  const ChunkBatch b = decode_chunk_batch(bytes);
  EXPECT_EQ(b.view, 3u);
  EXPECT_EQ(b.work.shadow, 400u);
  ASSERT_EQ(b.chunks.size(), 3u);
  EXPECT_EQ(b.chunks[2].index, 12u);
  EXPECT_EQ(b.chunks[2].newest_camera, 8u);
  ASSERT_EQ(b.chunks[2].pixels.size(), 6u);
  EXPECT_EQ(b.chunks[2].pixels[5].display, 0xff000005u);
  EXPECT_EQ(b.chunks[2].pixels[5].point[2], 2.0f);
  EXPECT_EQ(b.chunks[2].pixels[5].camera, 77u);
  EXPECT_EQ(bytes.size(), 4 + 8 + 32 + 4 + chunk_wire_bytes(4) + chunk_wire_bytes(5) + chunk_wire_bytes(6));

  JobBatch job;
  job.view = 9;
  job.frame = 1ull << 33;
  job.job = 12;
  job.pixels = {1, 2, 3};
  const std::vector<uint8_t> job_bytes = encode_batch(job);
  ASSERT_EQ(batch_kind(job_bytes), BatchKind::job);
  const JobBatch jb = decode_job_batch(job_bytes);
  EXPECT_EQ(jb.frame, 1ull << 33);
  EXPECT_EQ(jb.job, 12u);
  EXPECT_EQ(jb.pixels, (std::vector<uint32_t>{1, 2, 3}));

  const std::vector<uint8_t> removed = encode_batch(RemovedBatch{42});
  ASSERT_EQ(batch_kind(removed), BatchKind::removed);
  EXPECT_EQ(decode_removed_batch(removed).view, 42u);
}

TEST(ClusterWire, EveryTruncationAndEveryWrongCountIsAWireError) {
  const std::vector<uint8_t> bytes = encode_batch(chunk_batch());
  for (size_t n = 0; n < bytes.size(); ++n) {
    const std::span<const uint8_t> cut(bytes.data(), n);
    EXPECT_THROW(decode_chunk_batch(cut), WireError) << n << " of " << bytes.size() << " bytes";
  }
  std::vector<uint8_t> longer = bytes;
  longer.push_back(0);
  EXPECT_THROW(decode_chunk_batch(longer), WireError) << "a byte after the last chunk";
  std::vector<uint8_t> many = bytes;
  many[4 + 8 + 32] = 0xff;  // the chunk count's low byte: more chunks than the bytes hold
  EXPECT_THROW(decode_chunk_batch(many), WireError);
  std::vector<uint8_t> huge = bytes;
  huge[4 + 8 + 32 + 4 + 12 + 3] = 0x7f;  // the first chunk's pixel count: about 2^31
  EXPECT_THROW(decode_chunk_batch(huge), WireError);

  JobBatch job;
  job.pixels = {1, 2, 3};
  std::vector<uint8_t> job_bytes = encode_batch(job);
  for (size_t n = 0; n < job_bytes.size(); ++n)
    EXPECT_THROW(decode_job_batch(std::span<const uint8_t>(job_bytes.data(), n)), WireError) << n;
  job_bytes.push_back(0);
  EXPECT_THROW(decode_job_batch(job_bytes), WireError) << "pixels that are not whole words";
  const std::vector<uint8_t> junk{1, 2, 3, 4, 5};
  EXPECT_THROW(batch_kind(junk), WireError);
  EXPECT_THROW(decode_chunk_batch(encode_batch(job)), WireError) << "a job is not a chunk batch";
}

}  // namespace
}  // namespace frameless::cluster
