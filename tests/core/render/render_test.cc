// Tests of the PNG writer (decoded back with zlib) and the rasterizer.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>

#include "core/render/png.h"
#include "core/render/rasterizer.h"

namespace motionprior::render {
namespace {

uint32_t U32(const std::string& s, size_t at) {
  return (uint32_t(uint8_t(s[at])) << 24) | (uint32_t(uint8_t(s[at + 1])) << 16) |
         (uint32_t(uint8_t(s[at + 2])) << 8) | uint32_t(uint8_t(s[at + 3]));
}

TEST(PngTest, EncodesChunksWithValidCrcAndPixels) {
  Image image;
  image.width = 3, image.height = 2;
  for (int i = 0; i < 18; ++i) image.rgb.push_back(static_cast<uint8_t>(10 * i));
  absl::StatusOr<std::string> png = EncodePng(image);
  ASSERT_TRUE(png.ok()) << png.status();
  ASSERT_EQ(png->substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  size_t at = 8;
  std::string idat;
  std::vector<std::string> types;
  while (at < png->size()) {
    const uint32_t length = U32(*png, at);
    const std::string type = png->substr(at + 4, 4);
    const std::string data = png->substr(at + 8, length);
    const uint32_t crc = U32(*png, at + 8 + length);
    const std::string body = type + data;
    EXPECT_EQ(crc, crc32(0, reinterpret_cast<const Bytef*>(body.data()), body.size())) << type;
    if (type == "IHDR") {
      EXPECT_EQ(U32(data, 0), 3u);
      EXPECT_EQ(U32(data, 4), 2u);
    }
    if (type == "IDAT") idat += data;
    types.push_back(type);
    at += 12 + length;
  }
  EXPECT_EQ(types, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));
  std::string raw(2 * (1 + 9), '\0');
  uLongf raw_size = raw.size();
  ASSERT_EQ(uncompress(reinterpret_cast<Bytef*>(raw.data()), &raw_size, reinterpret_cast<const Bytef*>(idat.data()),
                       idat.size()),
            Z_OK);
  ASSERT_EQ(raw_size, 20u);
  EXPECT_EQ(raw[0], 0);                   // filter byte
  EXPECT_EQ(uint8_t(raw[1 + 4]), 40);     // row 0, pixel 1, green
  EXPECT_EQ(uint8_t(raw[10 + 1]), 90);    // row 1, pixel 0, red
  image.rgb.pop_back();
  EXPECT_FALSE(EncodePng(image).ok());
}

TEST(RasterizerTest, FillsATriangleAndKeepsTheNearerOne) {
  // Two overlapping squares' worth of triangles: the nearer (z = +1, toward a
  // front camera) is red and must win where they overlap.
  const std::vector<double> v = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0,   // far square, z = 0
                                 -0.5, -0.5, 1, 0.5, -0.5, 1, 0.5, 0.5, 1, -0.5, 0.5, 1};  // near, z = 1
  const std::vector<int64_t> f = {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7};
  const std::vector<std::array<uint8_t, 3>> colours = {{0, 0, 250}, {0, 0, 250}, {250, 0, 0}, {250, 0, 0}};
  RenderOptions options;
  options.width = options.height = 100;
  options.margin = 0;
  options.ambient = 1.0;  // flat colours
  absl::StatusOr<Image> image = RenderMesh(v, f, FrontCamera(), options, colours);
  ASSERT_TRUE(image.ok()) << image.status();
  auto pixel = [&](int x, int y) { return &image->rgb[3 * (y * 100 + x)]; };
  EXPECT_EQ(pixel(50, 50)[0], 250);  // centre: the near, red square
  EXPECT_EQ(pixel(50, 50)[2], 0);
  EXPECT_EQ(pixel(5, 5)[2], 250);    // corner: only the far, blue square
  EXPECT_FALSE(RenderMesh(v, {0, 1, 9}, FrontCamera(), options).ok());
}

}  // namespace
}  // namespace motionprior::render
