// The animated GIF writer, read back by a decoder written here from the
// GIF89a specification: the frames, their timing and looping, and every
// pixel near its colour.
#include "core/render/gif.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

namespace motionprior::render {
namespace {

struct DecodedGif {
  int width = 0, height = 0;
  std::vector<uint8_t> palette;             // 3 bytes per entry
  std::vector<std::vector<uint8_t>> frames;  // palette indices
  std::vector<int> delays;                   // centiseconds
  bool loops = false;
  std::string error;
};

// GIF's LZW: codes of growing width, least significant bit first.
std::vector<uint8_t> Lzw(const std::string& data, int min_code_size, std::string* error) {
  const int clear = 1 << min_code_size, end = clear + 1;
  std::vector<std::vector<uint8_t>> table;
  int width = min_code_size + 1, prev = -1;
  const auto reset = [&] {
    table.assign(clear + 2, {});
    for (int i = 0; i < clear; ++i) table[i] = {static_cast<uint8_t>(i)};
    width = min_code_size + 1;
    prev = -1;
  };
  reset();
  std::vector<uint8_t> out;
  size_t bit = 0;
  while (bit + width <= data.size() * 8) {
    int code = 0;
    for (int i = 0; i < width; ++i, ++bit) code |= ((static_cast<uint8_t>(data[bit / 8]) >> (bit % 8)) & 1) << i;
    if (code == clear) {
      reset();
      continue;
    }
    if (code == end) return out;
    std::vector<uint8_t> entry;
    if (code < static_cast<int>(table.size())) {
      entry = table[code];
      if (prev >= 0) {
        std::vector<uint8_t> added = table[prev];
        added.push_back(entry[0]);
        table.push_back(added);
      }
    } else if (code == static_cast<int>(table.size()) && prev >= 0) {
      entry = table[prev];
      entry.push_back(table[prev][0]);
      table.push_back(entry);
    } else {
      *error = "LZW code " + std::to_string(code) + " past the table (" + std::to_string(table.size()) + ")";
      return out;
    }
    out.insert(out.end(), entry.begin(), entry.end());
    prev = code;
    if (static_cast<int>(table.size()) == (1 << width) && width < 12) ++width;
  }
  *error = "no end code";
  return out;
}

DecodedGif Decode(const std::string& gif) {
  DecodedGif d;
  const auto u8 = [&](size_t i) { return static_cast<uint8_t>(gif.at(i)); };
  const auto u16 = [&](size_t i) { return u8(i) | (u8(i + 1) << 8); };
  if (gif.substr(0, 6) != "GIF89a") return d.error = "not GIF89a", d;
  d.width = u16(6);
  d.height = u16(8);
  size_t at = 13;
  if (u8(10) & 0x80) {
    const size_t entries = size_t{2} << (u8(10) & 7);
    d.palette.assign(gif.begin() + at, gif.begin() + at + 3 * entries);
    at += 3 * entries;
  }
  const auto blocks = [&](size_t* i) {
    std::string data;
    while (u8(*i) != 0) {
      data += gif.substr(*i + 1, u8(*i));
      *i += 1 + u8(*i);
    }
    *i += 1;
    return data;
  };
  while (at < gif.size()) {
    const uint8_t kind = u8(at);
    if (kind == 0x3B) return d;
    if (kind == 0x21) {
      const uint8_t label = u8(at + 1);
      at += 2;
      const size_t first = at;
      const std::string data = blocks(&at);
      if (label == 0xF9) d.delays.push_back(static_cast<uint8_t>(data[1]) | (static_cast<uint8_t>(data[2]) << 8));
      if (label == 0xFF && gif.substr(first + 1, 11) == "NETSCAPE2.0") d.loops = true;
      continue;
    }
    if (kind != 0x2C) return d.error = "unknown block " + std::to_string(kind), d;
    if (u16(at + 5) != d.width || u16(at + 7) != d.height || (u8(at + 9) & 0x80)) {
      return d.error = "a partial frame or a local palette", d;
    }
    at += 10;
    const int min_code_size = u8(at++);
    const std::string data = blocks(&at);
    d.frames.push_back(Lzw(data, min_code_size, &d.error));
    if (!d.error.empty()) return d;
  }
  d.error = "no trailer";
  return d;
}

// A gradient with a moving square: more distinct colours than fit in 256,
// and enough pixels to fill the LZW table (and clear it) many times.
std::vector<Image> Frames(int count, int w, int h) {
  std::vector<Image> frames;
  for (int f = 0; f < count; ++f) {
    Image image{w, h, std::vector<uint8_t>(static_cast<size_t>(w) * h * 3)};
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        uint8_t* p = &image.rgb[(static_cast<size_t>(y) * w + x) * 3];
        const bool square = x >= 10 + 5 * f && x < 30 + 5 * f && y >= 10 && y < 30;
        p[0] = square ? 220 : static_cast<uint8_t>(x * 255 / w);
        p[1] = square ? 40 : static_cast<uint8_t>(y * 255 / h);
        p[2] = square ? 40 : static_cast<uint8_t>((x + y) * 127 / (w + h));
      }
    }
    frames.push_back(std::move(image));
  }
  return frames;
}

TEST(GifTest, FramesReadBackNearTheirColours) {
  const std::vector<Image> frames = Frames(4, 173, 111);
  auto gif = EncodeAnimatedGif(frames, 7);
  ASSERT_TRUE(gif.ok()) << gif.status();
  const DecodedGif d = Decode(*gif);
  ASSERT_TRUE(d.error.empty()) << d.error;
  EXPECT_EQ(d.width, 173);
  EXPECT_EQ(d.height, 111);
  EXPECT_TRUE(d.loops);
  ASSERT_EQ(d.frames.size(), 4u);
  EXPECT_EQ(d.delays, std::vector<int>(4, 7));
  ASSERT_EQ(d.palette.size(), 256u * 3);
  for (size_t f = 0; f < frames.size(); ++f) {
    ASSERT_EQ(d.frames[f].size(), 173u * 111u);
    int worst = 0;
    double sum = 0.0;
    for (size_t i = 0; i < d.frames[f].size(); ++i) {
      for (int c = 0; c < 3; ++c) {
        const int error = std::abs(static_cast<int>(d.palette[d.frames[f][i] * 3 + c]) -
                                   static_cast<int>(frames[f].rgb[i * 3 + c]));
        worst = std::max(worst, error);
        sum += error;
      }
    }
    // 19,000 colours of a smooth gradient in 256: bands, but near.
    EXPECT_LE(worst, 32) << "frame " << f;
    EXPECT_LE(sum / (3.0 * d.frames[f].size()), 8.0) << "frame " << f;
  }
  // The square's colour is exact where it is drawn: it is among the most frequent.
  const size_t inside = (20 * 173 + 20) * 1;
  EXPECT_NEAR(d.palette[d.frames[0][inside] * 3], 220, 4);
}

TEST(GifTest, AFlatImageIsExact) {
  Image image{64, 48, std::vector<uint8_t>(64 * 48 * 3, 0)};
  for (size_t i = 0; i < image.rgb.size(); i += 3) image.rgb[i + 2] = 200;
  auto gif = EncodeAnimatedGif({image, image}, 10);
  ASSERT_TRUE(gif.ok()) << gif.status();
  const DecodedGif d = Decode(*gif);
  ASSERT_TRUE(d.error.empty()) << d.error;
  ASSERT_EQ(d.frames.size(), 2u);
  for (uint8_t index : d.frames[1]) ASSERT_EQ(d.palette[index * 3 + 2], 200);
}

TEST(GifTest, BadInputIsRefusedNamingWhatIsWrong) {
  EXPECT_NE(EncodeAnimatedGif({}, 10).status().message().find("no frames"), std::string::npos);
  const std::vector<Image> two = {Frames(1, 20, 20)[0], Frames(1, 21, 20)[0]};
  EXPECT_NE(EncodeAnimatedGif(two, 10).status().message().find("frame 1 is 21x20"), std::string::npos);
  EXPECT_NE(EncodeAnimatedGif(Frames(1, 20, 20), 1).status().message().find("delay 1 cs"), std::string::npos);
  EXPECT_FALSE(WriteAnimatedGif("/nonexistent-dir/x.gif", Frames(1, 20, 20), 10).ok());
}

}  // namespace
}  // namespace motionprior::render
