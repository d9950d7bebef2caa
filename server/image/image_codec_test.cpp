// The codec module opened on first use: the one beside the binaries is this build's, a missing
// or foreign module is a reason (never a crash), and a UserError thrown inside the module is
// caught outside it as one.
#include "image/image_codec.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "util/user_error.h"

namespace frameless {
namespace {

TEST(ImageCodec, TheModuleBesideTheBinaryIsThisBuilds) {
  const ImageCodec& codec = image_codec();
  EXPECT_EQ(codec.version, kImageCodecVersion);
  EXPECT_TRUE(can_write_image("a.png"));
  EXPECT_TRUE(can_write_image("a.EXR"));
  EXPECT_FALSE(can_write_image("a.unknownformat"));
  Image image(2, 1);
  image.at(1, 0) = glm::vec3(1.0f, 0.5f, 0.0f);
  const std::vector<uint8_t> png = encode_png(image);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(std::string(png.begin(), png.begin() + 4), "\x89PNG");
}

TEST(ImageCodec, AMissingModuleIsAReason) {
  std::string why;
  EXPECT_EQ(open_image_codec("/nonexistent/libframeless_image_codec.so", why), nullptr);
  EXPECT_NE(why.find("/nonexistent/libframeless_image_codec.so"), std::string::npos) << why;
}

TEST(ImageCodec, ALibraryThatIsNoCodecIsRefused) {
  std::string why;
  EXPECT_EQ(open_image_codec("libm.so.6", why), nullptr);
  EXPECT_NE(why.find("not an image codec"), std::string::npos) << why;
}

TEST(ImageCodec, AFileItCannotReadIsAUserErrorNamingIt) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "frameless_not_a.png";
  std::ofstream(path) << "this is no PNG";
  try {
    read_image(path.string());
    FAIL() << "read a file that is no image";
  } catch (const UserError& e) {
    EXPECT_EQ(e.where().file, path.string());
    EXPECT_NE(std::string(e.what()).find("cannot read image"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace frameless
