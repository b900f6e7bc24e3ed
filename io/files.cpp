// Files: whole reads, atomic writes, and sets of outputs that land together.
#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <new>
#include <sstream>

#include "core/detail/oom_status.h"
#include "io/file_pieces.h"
#include "vhx/io.h"

namespace vhx {

namespace fs = std::filesystem;

namespace {

std::string errno_text() { return std::strerror(errno); }

std::string temp_name_for(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  std::ostringstream os;
  const fs::path p(path);
  os << (p.has_parent_path() ? p.parent_path().string() + "/" : std::string()) << "."
     << p.filename().string() << ".vhx-tmp-" << ::getpid() << "-" << counter++;
  return os.str();
}

// Writes the pieces to a new file `path` with writev, a round of up to 256
// pieces at a time, resuming where a short write stopped (every atomic
// write, one piece or many, comes here).
Status write_whole_pieces(const std::string& path, const detail::FilePiece* p, std::size_t n,
                          bool sync) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) return Status(Code::kIoError, path + ": cannot create: " + errno_text());
  constexpr std::size_t kRound = 256;
  ::iovec iov[kRound];
  std::size_t k = 0, off = 0;  // the next byte: piece k, offset off
  bool write_ok = true;
  int saved = 0;
  while (k < n) {
    std::size_t m = 0, bytes = 0;
    for (std::size_t q = k; q < n && m < kRound; ++q, ++m) {
      const std::size_t skip = q == k ? off : 0;
      iov[m].iov_base = const_cast<char*>(static_cast<const char*>(p[q].data) + skip);
      iov[m].iov_len = p[q].size - skip;
      bytes += iov[m].iov_len;
    }
    const ::ssize_t w = bytes == 0 ? 0 : ::writev(fd, iov, static_cast<int>(m));
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 || (w == 0 && bytes > 0)) {
      write_ok = false;
      saved = w < 0 ? errno : ENOSPC;
      break;
    }
    std::size_t left = static_cast<std::size_t>(w);
    while (k < n && left >= p[k].size - off) {
      left -= p[k].size - off;
      ++k;
      off = 0;
    }
    off += left;
  }
  if (write_ok && sync && ::fsync(fd) != 0) {
    write_ok = false;
    saved = errno;
  }
  if (::close(fd) != 0 && write_ok) {
    write_ok = false;
    saved = errno;
  }
  if (!write_ok) {
    std::remove(path.c_str());
    errno = saved;
    return Status(Code::kIoError, path + ": write failed: " + errno_text());
  }
  return Status::Ok();
}

// Writes the pieces to a new temporary file beside `path` and names it in
// *tmp (nothing is left behind on failure).
Status write_pieces_beside(const std::string& path, const detail::FilePiece* pieces,
                           std::size_t count, bool sync, std::string* tmp) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return Status(Code::kIoError, path + ": is a directory");
  *tmp = temp_name_for(path);
  const Status s = write_whole_pieces(*tmp, pieces, count, sync);
  if (!s.ok()) return Status(Code::kIoError, path + ": " + s.message());
  return Status::Ok();
}

Status write_beside(const std::string& path, const std::string& bytes, bool sync,
                    std::string* tmp) {
  const detail::FilePiece piece{bytes.data(), bytes.size()};
  return write_pieces_beside(path, &piece, 1, sync, tmp);
}

// Renames the temporary file over `path`; on failure removes it.
Status move_into_place(const std::string& tmp, const std::string& path, const char* note) {
  if (std::rename(tmp.c_str(), path.c_str()) == 0) return Status::Ok();
  const std::string why = errno_text();
  std::remove(tmp.c_str());
  return Status(Code::kIoError, path + ": cannot move the new file into place: " + why + note);
}

Status read_file_impl(const std::string& path, std::string* bytes) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return Status(Code::kIoError, path + ": is a directory");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return Status(Code::kIoError, path + ": cannot open: " + errno_text());
  // One read of the size the file has, then whatever more it turns out to
  // hold (a pipe, a file that grew).
  std::string data;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > 0 && size < (std::uintmax_t{1} << 40))
    data.resize(static_cast<std::size_t>(size));
  std::size_t got = data.empty() ? 0 : std::fread(&data[0], 1, data.size(), f);
  data.resize(got);
  char chunk[65536];
  for (std::size_t n; (n = std::fread(chunk, 1, sizeof chunk, f)) > 0;) data.append(chunk, n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return Status(Code::kIoError, path + ": read failed: " + errno_text());
  *bytes = std::move(data);
  return Status::Ok();
}

}  // namespace

Status read_file(const std::string& path, std::string* bytes) {
  try {
    return read_file_impl(path, bytes);
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, path + ": out of host memory reading the file");
    });
  }
}

namespace detail {

Status write_pieces_atomic(const std::string& path, const FilePiece* pieces, std::size_t count,
                           const WriteOptions& options) {
  try {
    std::string tmp;
    const Status s = write_pieces_beside(path, pieces, count, options.sync, &tmp);
    return s.ok() ? move_into_place(tmp, path, "") : s;
  } catch (const std::bad_alloc&) {
    return status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, path + ": out of host memory writing the file");
    });
  }
}

}  // namespace detail

Status write_file_atomic(const std::string& path, const std::string& bytes,
                         const WriteOptions& options) {
  const detail::FilePiece piece{bytes.data(), bytes.size()};
  return detail::write_pieces_atomic(path, &piece, 1, options);
}

void OutputSet::stage(const std::string& path, std::string bytes) {
  files_.emplace_back(path, std::move(bytes));
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec1, ec2;
  if (fs::exists(a, ec1) && fs::exists(b, ec2)) {
    std::error_code ec;
    const bool eq = fs::equivalent(a, b, ec);
    if (!ec) return eq;
  }
  const fs::path ca = fs::weakly_canonical(fs::absolute(a, ec1), ec1);
  const fs::path cb = fs::weakly_canonical(fs::absolute(b, ec2), ec2);
  return ca == cb;
}

Status OutputSet::check_against(const std::vector<std::string>& inputs) const {
  for (std::size_t k = 0; k < files_.size(); ++k) {
    for (const std::string& in : inputs) {
      if (!in.empty() && same_file(files_[k].first, in)) {
        return Status(Code::kInvalidArgument,
                      "refusing to write " + files_[k].first + ": it is an input (" + in + ")");
      }
    }
    for (std::size_t m = 0; m < k; ++m) {
      if (same_file(files_[k].first, files_[m].first)) {
        return Status(Code::kInvalidArgument,
                      "two outputs go to the same file: " + files_[k].first);
      }
    }
  }
  return Status::Ok();
}

Status OutputSet::commit(const WriteOptions& options) {
  std::vector<std::string> temps;
  for (const auto& [path, bytes] : files_) {
    std::string tmp;
    const Status s = write_beside(path, bytes, options.sync, &tmp);
    if (!s.ok()) {
      for (const std::string& t : temps) std::remove(t.c_str());
      return s;
    }
    temps.push_back(tmp);
  }
  for (std::size_t k = 0; k < files_.size(); ++k) {
    const Status s =
        move_into_place(temps[k], files_[k].first, k > 0 ? " (earlier outputs were written)" : "");
    if (!s.ok()) {
      for (std::size_t m = k + 1; m < temps.size(); ++m) std::remove(temps[m].c_str());
      return s;
    }
  }
  files_.clear();
  return Status::Ok();
}

}  // namespace vhx
