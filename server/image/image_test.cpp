// Image files by value: EXR and TIFF keep the linear floats as given (beyond 1, below 1/255),
// EXR the AOV channels by name and type, PNG the clamped 8-bit picture; and a still's channels
// are what its samples hit.
#include "image/image.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "render/still.h"
#include "formats/scene_file.h"
#include "util/user_error.h"

namespace frameless {
namespace {

std::string temp(const std::string& name) { return (std::filesystem::temp_directory_path() / name).string(); }

PixelChannels known_channels() {
  PixelChannels c;
  c.radiance = Image(3, 2);
  const float values[6][3] = {{0.15f, 2.5f, 1e-3f}, {0.0f, 1.0f, 0.5f}, {7.25f, 0.0039f, 0.2f},
                              {1e-6f, 100.0f, 0.75f}, {0.3f, 0.3f, 0.3f}, {0.0f, 0.0f, 0.0f}};
  for (size_t i = 0; i < 6; ++i) c.radiance.pixels[i] = {values[i][0], values[i][1], values[i][2]};
  c.depth = {1.5f, 2.25f, HUGE_VALF, 0.125f, 1000.0f, HUGE_VALF};
  c.normal = {{0, 1, 0}, {0, 0, 1}, {0, 0, 0}, {1, 0, 0}, {0.6f, 0.8f, 0}, {0, 0, 0}};
  c.object = {0, 3, UINT32_MAX, 41, 7, UINT32_MAX};
  return c;
}

TEST(ImageFiles, ExrKeepsTheLinearValuesAndTheAovsByNameAndType) {
  PixelChannels c = known_channels();
  const std::string path = temp("frameless_image_test.exr");
  write_image(c.radiance, path, &c, {Aov::depth, Aov::normal, Aov::object});
  auto in = OIIO::ImageInput::open(path);
  ASSERT_TRUE(in) << OIIO::geterror();
  const OIIO::ImageSpec& spec = in->spec();
  ASSERT_EQ(spec.nchannels, 8);
  std::vector<std::string> names(spec.channelnames.begin(), spec.channelnames.end());
  // OpenEXR stores channels sorted by name; what matters is that each is there by its name.
  for (const char* n : {"R", "G", "B", "Z", "N.X", "N.Y", "N.Z", "id"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  auto channel = [&](const std::string& n) { return int(std::find(names.begin(), names.end(), n) - names.begin()); };
  EXPECT_EQ(spec.channelformat(channel("R")), OIIO::TypeDesc::FLOAT) << "float, not half";
  EXPECT_EQ(spec.channelformat(channel("id")), OIIO::TypeDesc::UINT32);
  std::vector<float> values(6 * 8);
  ASSERT_TRUE(in->read_image(0, 0, 0, 8, OIIO::TypeDesc::FLOAT, values.data()));
  std::vector<uint32_t> ids(6);
  ASSERT_TRUE(in->read_image(0, 0, channel("id"), channel("id") + 1, OIIO::TypeDesc::UINT32, ids.data()));
  in->close();
  std::filesystem::remove(path);
  for (size_t i = 0; i < 6; ++i) {
    SCOPED_TRACE(i);
    auto at = [&](const std::string& n) { return values[i * 8 + size_t(channel(n))]; };
    EXPECT_EQ(at("R"), c.radiance.pixels[i].x);
    EXPECT_EQ(at("G"), c.radiance.pixels[i].y);
    EXPECT_EQ(at("B"), c.radiance.pixels[i].z);
    EXPECT_EQ(at("Z"), c.depth[i]);
    EXPECT_EQ(at("N.X"), c.normal[i].x);
    EXPECT_EQ(at("N.Y"), c.normal[i].y);
    EXPECT_EQ(at("N.Z"), c.normal[i].z);
    EXPECT_EQ(ids[i], c.object[i]);
  }
}

TEST(ImageFiles, TiffIsFloatAndPngTheClampedPicture) {
  PixelChannels c = known_channels();
  const std::string tif = temp("frameless_image_test.tif"), png = temp("frameless_image_test.png");
  write_image(c.radiance, tif, &c);
  write_image(c.radiance, png);
  Image t = read_image(tif), p = read_image(png);
  std::filesystem::remove(tif);
  std::filesystem::remove(png);
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(t.pixels[i], c.radiance.pixels[i]) << i;
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(std::lround(p.pixels[i][k] * 255.0f), std::lround(std::clamp(c.radiance.pixels[i][k], 0.0f, 1.0f) * 255.0f))
          << i;
  }
  EXPECT_EQ(t.pixels[0].x, 0.15f) << "the 0.15 radiance the 8-bit path read back as 38/255";
}

TEST(ImageFiles, AovNamesAreChecked) {
  EXPECT_EQ(parse_aovs("depth,object"), (std::vector<Aov>{Aov::depth, Aov::object}));
  EXPECT_EQ(parse_aovs("all"), (std::vector<Aov>{Aov::depth, Aov::normal, Aov::object}));
  EXPECT_TRUE(parse_aovs("none").empty());
  EXPECT_EQ(parse_aovs("normal,normal"), (std::vector<Aov>{Aov::normal}));
  for (const char* bad : {"depht", "depth,", ",depth", "albedo"}) EXPECT_THROW(parse_aovs(bad), UserError) << bad;
}

TEST(ImageFiles, AStillsChannelsAreWhatItsSamplesHit) {
  Scene scene = load_builtin_scene();
  StillSettings s;
  s.width = 40, s.height = 30, s.channels = true;
  StillResult r = render_still(scene, scene.camera, s);
  const PixelChannels& c = r.channels;
  ASSERT_EQ(c.depth.size(), 1200u);
  int hits = 0, sky = 0;
  for (size_t i = 0; i < c.depth.size(); ++i) {
    if (c.object[i] == UINT32_MAX) {
      ++sky;
      EXPECT_TRUE(std::isinf(c.depth[i]));
      EXPECT_EQ(c.normal[i], glm::vec3(0.0f));
    } else {
      ++hits;
      EXPECT_GT(c.depth[i], 0.0f);
      EXPECT_TRUE(std::isfinite(c.depth[i]));
      EXPECT_NEAR(glm::length(c.normal[i]), 1.0f, 1e-4f);
    }
    // At one sample a pixel the picture is the clamped radiance.
    EXPECT_EQ(r.image.pixels[i], glm::clamp(c.radiance.pixels[i], 0.0f, 1.0f));
  }
  EXPECT_GT(hits, 600) << "the floor and the spheres";
  EXPECT_GT(sky, 0) << "the sky above the horizon";
}

}  // namespace
}  // namespace frameless
