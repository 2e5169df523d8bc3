#include "core/render/gif.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "core/io/plain_files.h"

namespace motionprior::render {
namespace {

constexpr int kBins = 32 * 32 * 32;  // 5 bits per channel

int Bin(const uint8_t* rgb) { return ((rgb[0] >> 3) << 10) | ((rgb[1] >> 3) << 5) | (rgb[2] >> 3); }

void PutU16(std::string* out, int v) {
  out->push_back(static_cast<char>(v & 0xff));
  out->push_back(static_cast<char>((v >> 8) & 0xff));
}

// The palette: the 256 most frequent histogram bins over all frames (each
// the mean colour of its pixels), and every bin's nearest palette entry.
struct Palette {
  std::array<std::array<uint8_t, 3>, 256> colours{};
  std::vector<uint8_t> index_of_bin;  // [kBins]
};

Palette ChoosePalette(const std::vector<Image>& frames) {
  std::vector<int64_t> count(kBins, 0);
  std::vector<std::array<int64_t, 3>> sum(kBins, {0, 0, 0});
  for (const Image& frame : frames) {
    for (size_t i = 0; i < frame.rgb.size(); i += 3) {
      const int b = Bin(&frame.rgb[i]);
      count[b] += 1;
      for (int c = 0; c < 3; ++c) sum[b][c] += frame.rgb[i + c];
    }
  }
  std::vector<int> order(kBins);
  std::iota(order.begin(), order.end(), 0);
  std::partial_sort(order.begin(), order.begin() + 256, order.end(),
                    [&](int a, int b) { return count[a] > count[b]; });
  Palette palette;
  int used = 0;
  for (; used < 256 && count[order[used]] > 0; ++used) {
    for (int c = 0; c < 3; ++c) palette.colours[used][c] = static_cast<uint8_t>(sum[order[used]][c] / count[order[used]]);
  }
  palette.index_of_bin.assign(kBins, 0);
  for (int b = 0; b < kBins; ++b) {
    if (count[b] == 0) continue;  // no pixel falls there
    const int rgb[3] = {((b >> 10) & 31) * 8 + 4, ((b >> 5) & 31) * 8 + 4, (b & 31) * 8 + 4};
    int best = 0, best_distance = 1 << 30;
    for (int p = 0; p < used; ++p) {
      int d = 0;
      for (int c = 0; c < 3; ++c) d += (rgb[c] - palette.colours[p][c]) * (rgb[c] - palette.colours[p][c]);
      if (d < best_distance) best = p, best_distance = d;
    }
    palette.index_of_bin[b] = static_cast<uint8_t>(best);
  }
  return palette;
}

// GIF's variable-width LZW (8-bit symbols), least significant bit first, in
// sub-blocks of at most 255 bytes.
class LzwWriter {
 public:
  explicit LzwWriter(std::string* out) : out_(out) {}

  void Encode(const std::vector<uint8_t>& symbols) {
    out_->push_back(8);  // minimum code size
    Reset();
    Put(kClear);
    int prefix = -1;
    for (uint8_t s : symbols) {
      if (prefix < 0) {
        prefix = s;
        continue;
      }
      const int found = Find(prefix, s);
      if (found >= 0) {
        prefix = found;
        continue;
      }
      Put(prefix);
      if (next_code_ < 4096) {
        Insert(prefix, s, next_code_++);
        // The decoder widens its codes one code later than it fills the
        // table: widen when the code just assigned no longer fits.
        if (next_code_ - 1 == (1 << width_) && width_ < 12) ++width_;
      } else {
        Put(kClear);
        Reset();
      }
      prefix = s;
    }
    if (prefix >= 0) Put(prefix);
    Put(kEnd);
    if (bit_count_ > 0) Byte(static_cast<uint8_t>(bits_ & 0xff));
    Flush();
    out_->push_back(0);  // block terminator
  }

 private:
  static constexpr int kClear = 256, kEnd = 257, kTable = 8192;

  void Reset() {
    keys_.assign(kTable, -1);
    next_code_ = 258;
    width_ = 9;
  }
  static int Slot(int key) { return (key * 2654435761u >> 19) & (kTable - 1); }
  int Find(int prefix, uint8_t s) const {
    const int key = (prefix << 8) | s;
    for (int i = Slot(key);; i = (i + 1) & (kTable - 1)) {
      if (keys_[i] == key) return codes_[i];
      if (keys_[i] < 0) return -1;
    }
  }
  void Insert(int prefix, uint8_t s, int code) {
    const int key = (prefix << 8) | s;
    int i = Slot(key);
    while (keys_[i] >= 0) i = (i + 1) & (kTable - 1);
    keys_[i] = key;
    codes_[i] = code;
  }
  void Put(int code) {
    bits_ |= static_cast<uint32_t>(code) << bit_count_;
    bit_count_ += width_;
    while (bit_count_ >= 8) {
      Byte(static_cast<uint8_t>(bits_ & 0xff));
      bits_ >>= 8;
      bit_count_ -= 8;
    }
  }
  void Byte(uint8_t b) {
    block_.push_back(static_cast<char>(b));
    if (block_.size() == 255) Flush();
  }
  void Flush() {
    if (block_.empty()) return;
    out_->push_back(static_cast<char>(block_.size()));
    out_->append(block_);
    block_.clear();
  }

  std::string* out_;
  std::vector<int> keys_;
  std::array<int, kTable> codes_{};
  int next_code_ = 258, width_ = 9;
  uint32_t bits_ = 0;
  int bit_count_ = 0;
  std::string block_;
};

}  // namespace

absl::StatusOr<std::string> EncodeAnimatedGif(const std::vector<Image>& frames, int delay_centiseconds) {
  if (frames.empty()) return absl::InvalidArgumentError("EncodeAnimatedGif: no frames");
  const int w = frames[0].width, h = frames[0].height;
  if (w <= 0 || h <= 0 || w > 65535 || h > 65535) {
    return absl::InvalidArgumentError(absl::StrCat("EncodeAnimatedGif: frame size ", w, "x", h, " (1-65535 a side)"));
  }
  for (size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].width != w || frames[i].height != h ||
        frames[i].rgb.size() != static_cast<size_t>(w) * static_cast<size_t>(h) * 3) {
      return absl::InvalidArgumentError(absl::StrCat("EncodeAnimatedGif: frame ", i, " is ", frames[i].width, "x",
                                                     frames[i].height, " with ", frames[i].rgb.size(),
                                                     " bytes; frame 0 is ", w, "x", h));
    }
  }
  if (delay_centiseconds < 2 || delay_centiseconds > 6553) {
    return absl::InvalidArgumentError(
        absl::StrCat("EncodeAnimatedGif: delay ", delay_centiseconds, " cs (2-6553; browsers slow anything faster)"));
  }
  const Palette palette = ChoosePalette(frames);
  std::string out = "GIF89a";
  PutU16(&out, w);
  PutU16(&out, h);
  out.push_back(static_cast<char>(0xF7));  // a global table of 256 colours
  out.push_back(0);                        // background colour index
  out.push_back(0);                        // square pixels
  for (const auto& c : palette.colours) out.append(reinterpret_cast<const char*>(c.data()), 3);
  // Loop forever (the NETSCAPE2.0 extension).
  out.append("\x21\xFF\x0BNETSCAPE2.0\x03\x01\x00\x00\x00", 19);
  std::vector<uint8_t> indices(static_cast<size_t>(w) * h);
  for (const Image& frame : frames) {
    out.append("\x21\xF9\x04\x04", 4);  // graphic control: keep the frame until the next
    PutU16(&out, delay_centiseconds);
    out.append("\x00\x00", 2);
    out.push_back(0x2C);  // image descriptor: the whole screen, no local table
    PutU16(&out, 0);
    PutU16(&out, 0);
    PutU16(&out, w);
    PutU16(&out, h);
    out.push_back(0);
    for (size_t i = 0; i < indices.size(); ++i) indices[i] = palette.index_of_bin[Bin(&frame.rgb[i * 3])];
    LzwWriter(&out).Encode(indices);
  }
  out.push_back(0x3B);
  return out;
}

absl::Status WriteAnimatedGif(const std::string& path, const std::vector<Image>& frames, int delay_centiseconds) {
  absl::StatusOr<std::string> bytes = EncodeAnimatedGif(frames, delay_centiseconds);
  if (!bytes.ok()) return bytes.status();
  return io::WriteTextFile(path, *bytes);
}

}  // namespace motionprior::render
