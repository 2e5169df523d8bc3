#include "core/io/npz.h"

#include "absl/strings/string_view.h"
#include <zip.h>

#include <cstdio>
#include <memory>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/util/status_macros.h"

namespace motionprior::io {
namespace {

// Member sizes above this are refused before allocation (corrupt headers can
// claim anything).
constexpr zip_uint64_t kMaxMemberBytes = zip_uint64_t{1} << 36;

std::string ZipErrorString(int code) {
  zip_error_t error;
  zip_error_init_with_code(&error, code);
  std::string message = zip_error_strerror(&error);
  zip_error_fini(&error);
  return message;
}

struct ZipCloser {
  void operator()(zip_t* archive) const {
    if (archive != nullptr) zip_discard(archive);
  }
};
using ZipPtr = std::unique_ptr<zip_t, ZipCloser>;

struct ZipFileCloser {
  void operator()(zip_file_t* file) const {
    if (file != nullptr) zip_fclose(file);
  }
};

absl::StatusOr<NpzArchive> ReadMembers(zip_t* archive, absl::string_view source) {
  NpzArchive result;
  result.source = std::string(source);
  const zip_int64_t count = zip_get_num_entries(archive, 0);
  for (zip_int64_t i = 0; i < count; ++i) {
    zip_stat_t stat;
    zip_stat_init(&stat);
    if (zip_stat_index(archive, i, 0, &stat) != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(source, ": cannot read zip entry ", i, ": ", zip_strerror(archive)));
    }
    std::string name = stat.name != nullptr ? stat.name : "";
    if (!name.empty() && name.back() == '/') continue;  // A folder entry.
    if (stat.size > kMaxMemberBytes) {
      return absl::InvalidArgumentError(absl::StrCat(source, ":", name, ": member of ", stat.size, " bytes is too large"));
    }
    std::unique_ptr<zip_file_t, ZipFileCloser> file(zip_fopen_index(archive, i, 0));
    if (file == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat(source, ":", name, ": cannot open: ", zip_strerror(archive)));
    }
    std::string bytes(stat.size, '\0');
    zip_int64_t got = 0;
    while (static_cast<zip_uint64_t>(got) < stat.size) {
      const zip_int64_t n = zip_fread(file.get(), bytes.data() + got, stat.size - got);
      if (n <= 0) {
        return absl::InvalidArgumentError(absl::StrCat(source, ":", name, ": corrupt or truncated member (read ", got,
                                                       " of ", stat.size, " bytes): ", zip_file_strerror(file.get())));
      }
      got += n;
    }
    // libzip compares the member's CRC-32 only when a read reaches its end:
    // one more read makes it, so a corrupt stored (uncompressed) member —
    // numpy's default — is refused instead of parsed.
    char past_end;
    if (zip_fread(file.get(), &past_end, 1) != 0) {
      return absl::InvalidArgumentError(absl::StrCat(source, ":", name, ": corrupt member (CRC-32 mismatch or trailing data): ",
                                                     zip_file_strerror(file.get())));
    }
    std::string key(absl::StripSuffix(name, ".npy"));
    MP_ASSIGN_OR_RETURN(NpyArray array, ParseNpy(bytes, absl::StrCat(source, ":", key)));
    result.arrays.emplace(std::move(key), std::move(array));
  }
  return result;
}

}  // namespace

const NpyArray* NpzArchive::Find(absl::string_view key) const {
  auto it = arrays.find(std::string(key));
  return it == arrays.end() ? nullptr : &it->second;
}

absl::StatusOr<const NpyArray*> NpzArchive::Get(absl::string_view key) const {
  const NpyArray* array = Find(key);
  if (array == nullptr) {
    // The file is there but not what was expected: a bad argument, not a
    // missing file (tools map NOT_FOUND to "file not found").
    return absl::InvalidArgumentError(absl::StrCat(source, ": missing key '", key, "'"));
  }
  return array;
}

absl::StatusOr<NpzArchive> ReadNpz(const std::string& path) {
  int error = 0;
  ZipPtr archive(zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &error));
  if (archive == nullptr) {
    if (error == ZIP_ER_NOENT || error == ZIP_ER_OPEN) {
      return absl::NotFoundError(absl::StrCat(path, ": cannot open: ", ZipErrorString(error)));
    }
    return absl::InvalidArgumentError(absl::StrCat(path, ": not a valid .npz (zip) archive: ", ZipErrorString(error)));
  }
  return ReadMembers(archive.get(), path);
}

absl::StatusOr<NpzArchive> ParseNpz(absl::string_view bytes, absl::string_view source) {
  zip_error_t error;
  zip_error_init(&error);
  zip_source_t* src = zip_source_buffer_create(bytes.data(), bytes.size(), 0, &error);
  if (src == nullptr) {
    std::string message = zip_error_strerror(&error);
    zip_error_fini(&error);
    return absl::InternalError(absl::StrCat(source, ": ", message));
  }
  ZipPtr archive(zip_open_from_source(src, ZIP_RDONLY | ZIP_CHECKCONS, &error));
  if (archive == nullptr) {
    std::string message = zip_error_strerror(&error);
    zip_error_fini(&error);
    zip_source_free(src);
    return absl::InvalidArgumentError(absl::StrCat(source, ": not a valid .npz (zip) archive: ", message));
  }
  zip_error_fini(&error);
  return ReadMembers(archive.get(), source);
}

absl::Status WriteNpz(const std::string& path, const std::map<std::string, NpyArray>& arrays, bool compress) {
  const std::string temp_path = path + ".tmp";
  std::remove(temp_path.c_str());
  int error = 0;
  zip_t* raw = zip_open(temp_path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
  if (raw == nullptr) {
    return absl::PermissionDeniedError(absl::StrCat(path, ": cannot create: ", ZipErrorString(error)));
  }
  ZipPtr archive(raw);
  // libzip reads the sources at zip_close time, so the buffers must live until then.
  std::vector<std::string> buffers;
  buffers.reserve(arrays.size());
  for (const auto& [key, array] : arrays) {
    buffers.push_back(SerializeNpy(array));
    zip_source_t* src = zip_source_buffer(archive.get(), buffers.back().data(), buffers.back().size(), 0);
    if (src == nullptr) return absl::InternalError(absl::StrCat(path, ": ", zip_strerror(archive.get())));
    const zip_int64_t index = zip_file_add(archive.get(), (key + ".npy").c_str(), src, ZIP_FL_OVERWRITE | ZIP_FL_ENC_UTF_8);
    if (index < 0) {
      zip_source_free(src);
      return absl::InternalError(absl::StrCat(path, ": cannot add '", key, "': ", zip_strerror(archive.get())));
    }
    zip_set_file_compression(archive.get(), index, compress ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0);
    // Fixed timestamps keep rebuilt files byte-identical.
    zip_file_set_mtime(archive.get(), index, 315532800, 0);
  }
  if (zip_close(archive.get()) != 0) {
    const std::string message = zip_strerror(archive.get());
    return absl::InternalError(absl::StrCat(path, ": cannot write: ", message));
  }
  archive.release();  // zip_close freed it.
  if (std::rename(temp_path.c_str(), path.c_str()) != 0) {
    std::remove(temp_path.c_str());
    return absl::PermissionDeniedError(absl::StrCat(path, ": cannot rename temporary file into place"));
  }
  return absl::OkStatus();
}

}  // namespace motionprior::io
