// Whole-file reads and atomic writes. A write goes to a temporary file in the same directory, is fsync'ed,
// then renamed over the target, so a reader never sees a half-written checkpoint and a crash never loses
// the previous one.
#pragma once

#include <cstdint>
#include <string>

namespace snake_rl
{
/// Reads a whole file; throws IoError naming the path.
std::string readFile(const std::string& path);

/// Writes `bytes` to `path` atomically (temp file `path`.tmp.<pid>.<n>, fsync, rename, fsync of the directory);
/// throws IoError. First removes the temp files of `path` that processes no longer alive left behind (a write
/// cut short by SIGKILL).
void writeFileAtomic(const std::string& path, const std::string& bytes);

/// Removes every temporary file of writeFileAtomic's in `dir` (`<name>.tmp.<pid>.<n>`) whose process no longer
/// exists: what writes cut short by SIGKILL or a power loss left behind. Those of live processes stay. Returns
/// how many were removed.
int removeStaleTemporaryFiles(const std::string& dir);

/// A self-checking container: magic (8 bytes), format version, kind string, payload size, CRC-32 of the
/// payload, payload. Used for network files and checkpoints.
std::string wrapContainer(const std::string& magic, uint32_t version, const std::string& kind,
                          const std::string& payload);

/// Checks magic, version, kind, size and checksum and returns the payload; throws SerializationError
/// naming `context` (usually the file path) and what did not match.
/// The same for any format version in [oldest, newest]; the file's version goes to `version` if given.
std::string unwrapContainer(const std::string& bytes, const std::string& magic, uint32_t oldest, uint32_t newest,
                            const std::string& kind, const std::string& context, uint32_t* version);
std::string unwrapContainer(const std::string& bytes, const std::string& magic, uint32_t version,
                            const std::string& kind, const std::string& context);

}  // namespace snake_rl
