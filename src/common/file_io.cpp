// Whole-file reads, atomic writes and the checked container format.
#include "snake_rl/common/file_io.h"

#include <dirent.h>
#include <fcntl.h>
#include <unistd.h>
#include <csignal>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace
{
std::string errnoText()
{
  return std::strerror(errno);
}

std::string parentDir(const std::string& path)
{
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos)
    return ".";
  if (slash == 0)
    return "/";
  return path.substr(0, slash);
}
/// The pid in a temporary file's name "<target>.tmp.<pid>.<n>" (writeFileAtomic's), or 0 if it is not one.
long temporaryFilePid(const std::string& name)
{
  const auto at = name.rfind(".tmp.");
  if (at == std::string::npos || at == 0)
    return 0;
  const std::string rest = name.substr(at + 5);
  const auto dot = rest.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == rest.size() ||
      rest.find_first_not_of("0123456789", dot + 1) != std::string::npos)
    return 0;
  // Named: `end` points into it, so it must outlive the check (AddressSanitizer found a temporary here).
  const std::string digits = rest.substr(0, dot);
  char* end = nullptr;
  const long pid = std::strtol(digits.c_str(), &end, 10);
  return end != nullptr && *end == '\0' && pid > 0 ? pid : 0;
}

/// Removes the temporary files in `dir` whose name starts with `prefix` (all of them for "") and whose writer
/// no longer exists. Returns how many.
int removeStale(const std::string& dir, const std::string& prefix)
{
  DIR* d = ::opendir(dir.c_str());
  if (!d)
    return 0;
  int removed = 0;
  while (const dirent* e = ::readdir(d))
  {
    const std::string name = e->d_name;
    if (name.compare(0, prefix.size(), prefix) != 0)
      continue;
    const long pid = temporaryFilePid(name);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH &&
        ::unlink((dir + "/" + name).c_str()) == 0)
      ++removed;
  }
  ::closedir(d);
  return removed;
}

/// Removes `path`.tmp.<pid>.<n> files of processes that no longer exist.
void removeStaleTemporaries(const std::string& path)
{
  const auto slash = path.find_last_of('/');
  removeStale(parentDir(path), (slash == std::string::npos ? path : path.substr(slash + 1)) + ".tmp.");
}
}  // namespace

int removeStaleTemporaryFiles(const std::string& dir)
{
  return removeStale(dir, "");
}

std::string readFile(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw IoError("cannot open '" + path + "' for reading: " + errnoText());
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad())
    throw IoError("error reading '" + path + "'");
  return ss.str();
}

void writeFileAtomic(const std::string& path, const std::string& bytes)
{
  removeStaleTemporaries(path);
  std::random_device rd;
  const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(rd());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0)
    throw IoError("cannot create '" + tmp + "': " + errnoText());
  size_t done = 0;
  while (done < bytes.size())
  {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0)
    {
      if (errno == EINTR)
        continue;
      const std::string err = errnoText();
      ::close(fd);
      ::unlink(tmp.c_str());
      throw IoError("cannot write '" + tmp + "': " + err);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0)
  {
    const std::string err = errnoText();
    ::unlink(tmp.c_str());
    throw IoError("cannot flush '" + tmp + "': " + err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0)
  {
    const std::string err = errnoText();
    ::unlink(tmp.c_str());
    throw IoError("cannot rename '" + tmp + "' to '" + path + "': " + err);
  }
  // Make the rename itself durable.
  const int dfd = ::open(parentDir(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0)
  {
    ::fsync(dfd);
    ::close(dfd);
  }
}

std::string wrapContainer(const std::string& magic, uint32_t version, const std::string& kind,
                          const std::string& payload)
{
  if (magic.size() != 8)
    throw InvalidArgument("container magic must be 8 bytes, got '" + magic + "'");
  BinaryWriter w;
  w.writeBytes(magic.data(), 8);
  w.write<uint32_t>(version);
  w.writeString(kind);
  w.write<uint64_t>(payload.size());
  w.write<uint32_t>(crc32(payload.data(), payload.size()));
  w.writeBytes(payload.data(), payload.size());
  return w.release();
}

std::string unwrapContainer(const std::string& bytes, const std::string& magic, uint32_t version,
                            const std::string& kind, const std::string& context)
{
  return unwrapContainer(bytes, magic, version, version, kind, context, nullptr);
}

std::string unwrapContainer(const std::string& bytes, const std::string& magic, uint32_t oldest, uint32_t newest,
                            const std::string& kind, const std::string& context, uint32_t* version)
{
  BinaryReader r(bytes, context);
  if (bytes.size() < 8 || bytes.compare(0, 8, magic) != 0)
    r.fail("not a " + kind + " file (bad magic)");
  char m[8];
  r.readBytes(m, 8);
  const auto v = r.read<uint32_t>();
  if (v < oldest || v > newest)
    r.fail("format version " + std::to_string(v) + ", this build reads version" +
           (oldest == newest ? " " + std::to_string(newest)
                             : "s " + std::to_string(oldest) + " to " + std::to_string(newest)));
  if (version)
    *version = v;
  const std::string k = r.readString();
  if (k != kind)
    r.fail("holds a '" + k + "', expected a '" + kind + "'");
  const auto size = r.read<uint64_t>();
  const auto crc = r.read<uint32_t>();
  if (size != r.remaining())
    r.fail("payload is " + std::to_string(r.remaining()) + " bytes, header says " + std::to_string(size) +
           " (truncated or padded file)");
  std::string payload = bytes.substr(r.position());
  if (crc32(payload.data(), payload.size()) != crc)
    r.fail("checksum mismatch (corrupt file)");
  return payload;
}

}  // namespace snake_rl
