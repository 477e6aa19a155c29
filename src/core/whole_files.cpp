#include "canopy_mcl/whole_files.h"

#include "canopy_mcl/errors.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace canopy_mcl {

namespace {

std::string aside(const std::string& path) { return path + ".part" + std::to_string(::getpid()); }

[[noreturn]] void fail(const std::string& path, int error) {
  throw FileError("cannot write " + path + ": " + std::strerror(error));
}

// Writes `data` to `tmp`; returns 0 or the errno that stopped it (the file then removed).
int writeFlushed(const std::string& tmp, const std::string& data) {
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return errno;
  int error = 0;
  for (size_t done = 0; done < data.size() && !error;) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno != EINTR) error = errno;
    if (n > 0) done += static_cast<size_t>(n);
  }
  if (!error && ::fsync(fd) != 0) error = errno;  // a full disk may say so only here
  if (::close(fd) != 0 && !error) error = errno;
  if (error) ::unlink(tmp.c_str());
  return error;
}

}  // namespace

void writeWholeFiles(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::string> written;
  auto discard = [&] {
    for (const std::string& t : written) ::unlink(t.c_str());
  };
  for (const auto& [path, data] : files) {
    const std::string tmp = aside(path);
    if (const int error = writeFlushed(tmp, data)) {
      discard();
      fail(path, error);
    }
    written.push_back(tmp);
  }
  for (size_t i = 0; i < files.size(); ++i) {
    if (std::rename(written[i].c_str(), files[i].first.c_str()) != 0) {
      const int error = errno;
      for (size_t k = i; k < written.size(); ++k) ::unlink(written[k].c_str());
      for (size_t k = 0; k < i; ++k) ::unlink(files[k].first.c_str());  // no partial set left
      fail(files[i].first, error);
    }
  }
}

}  // namespace canopy_mcl
