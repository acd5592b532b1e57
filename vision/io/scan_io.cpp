#include "vision/io/scan_io.hpp"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "vision/io/io_detail.hpp"

namespace stevedore {
namespace io_detail {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

std::string ErrnoText(int error) {
  return std::error_code(error, std::generic_category()).message();
}

}  // namespace

Expected<std::vector<uint8_t>> ReadFileBytes(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (status.type() == std::filesystem::file_type::not_found)
    return NotFound(path + ": no such file");
  if (status.type() == std::filesystem::file_type::directory)
    return InvalidArgument(path + ": is a directory, not a scan file");
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) {
    const int error = errno;
    if (error == ENOENT) return NotFound(path + ": no such file");
    return InvalidArgument(path + ": cannot open: " + ErrnoText(error));
  }
  std::vector<uint8_t> bytes;
  if (std::fseek(file.get(), 0, SEEK_END) == 0) {
    const long size = std::ftell(file.get());
    if (size > 0 && std::fseek(file.get(), 0, SEEK_SET) == 0) {
      bytes.resize(static_cast<size_t>(size));
      const size_t got = std::fread(bytes.data(), 1, bytes.size(), file.get());
      if (std::ferror(file.get()))
        return InvalidArgument(path + ": read error: " + ErrnoText(errno));
      bytes.resize(got);  // the file shrank while we read it
      return bytes;
    }
  }
  // Not seekable (a pipe, /dev/stdin): read in chunks.
  std::clearerr(file.get());
  std::rewind(file.get());
  bytes.clear();
  uint8_t chunk[1 << 16];
  size_t got = 0;
  while ((got = std::fread(chunk, 1, sizeof(chunk), file.get())) > 0)
    bytes.insert(bytes.end(), chunk, chunk + got);
  if (std::ferror(file.get())) return InvalidArgument(path + ": read error: " + ErrnoText(errno));
  return bytes;
}

Status WriteFileAtomic(const std::string& path, std::span<const uint8_t> bytes) {
  const std::string tmp = path + ".tmp";
  {
    File file(std::fopen(tmp.c_str(), "wb"));
    if (!file) return InvalidArgument(path + ": cannot create " + tmp + ": " + ErrnoText(errno));
    const size_t put = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), file.get());
    const bool flushed = std::fflush(file.get()) == 0;
    const int error = errno;
    const bool closed = std::fclose(file.release()) == 0;
    if (put != bytes.size() || !flushed || !closed) {
      std::remove(tmp.c_str());
      return InvalidArgument(path + ": writing " + tmp + " failed: " + ErrnoText(error));
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    return InvalidArgument(path + ": cannot rename " + tmp + " to it: " + ec.message());
  }
  return {};
}

}  // namespace io_detail

namespace {

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

Status UnknownExtension(const std::string& path, const std::string& ext) {
  return InvalidArgument(path + ": unknown scan file extension " +
                         (ext.empty() ? std::string("(none)") : io_detail::Quote(ext)) +
                         ", expected .ply or .pcd");
}

}  // namespace

Status ScanReadOptions::Validate() const {
  if (max_points < 1)
    return InvalidArgument("scan_read.max_points = " + std::to_string(max_points) +
                           ", must be >= 1");
  return {};
}

Expected<Scan> ReadScan(const std::string& path, const ScanReadOptions& options) {
  const std::string ext = LowerExtension(path);
  if (ext == ".ply") return ReadPly(path, options);
  if (ext == ".pcd") return ReadPcd(path, options);
  return UnknownExtension(path, ext);
}

Status WriteScan(const Scan& scan, const std::string& path) {
  const std::string ext = LowerExtension(path);
  if (ext == ".ply") return WritePly(scan, path);
  if (ext == ".pcd") return WritePcd(scan, path);
  return UnknownExtension(path, ext);
}

}  // namespace stevedore
