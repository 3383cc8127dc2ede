#include "atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>

namespace qcar::recorder {

void write_file_atomically(const std::string& path, std::string_view bytes, const std::string& who) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (path.empty()) throw std::runtime_error(fmt::format("{}: empty output path", who));
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string tmpl = (dir / fmt::format(".{}.tmp.XXXXXX", target.filename().string())).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0)
    throw std::runtime_error(fmt::format("{}: cannot create a temporary file in '{}': {}", who,
                                         dir.string(), std::strerror(errno)));
  const auto fail = [&](const std::string& what) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmpl.c_str());
    throw std::runtime_error(fmt::format("{}: {} '{}': {}", who, what, path, std::strerror(e)));
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail("cannot write");
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fchmod(fd, 0644) != 0) fail("cannot set permissions of");
  if (::fsync(fd) != 0) fail("cannot fsync");
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    throw std::runtime_error(fmt::format("{}: cannot close '{}': {}", who, path, std::strerror(e)));
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    throw std::runtime_error(fmt::format("{}: cannot rename into '{}': {}", who, path, std::strerror(e)));
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {  // best effort: make the rename durable
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace qcar::recorder
