#include "gpmpc/setup/message_key.hpp"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "gpmpc/setup/config.hpp"

namespace gpmpc::setup {
namespace {

constexpr int kHexDigits = 2 * protocol::kKeyBytes;
// Room for the digits, a line end and some whitespace; a longer file is
// not a key file.
constexpr int kMaxFileBytes = 256;

[[noreturn]] void fail(const std::string& path, const std::string& problem) {
  throw ConfigError("key file " + path + ": " + problem);
}

// Closes the descriptor whatever happens.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) noexcept : fd_(fd) {}
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  int get() const noexcept { return fd_; }

 private:
  int fd_;
};

}  // namespace

protocol::MessageKey read_message_key(const std::string& path) {
  // O_NOFOLLOW: the permissions checked are the file's own, not a link's
  // target's that someone else may change.
  const FileDescriptor fd(::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC));
  if (fd.get() < 0) fail(path, std::strerror(errno));
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) fail(path, std::strerror(errno));
  if (!S_ISREG(st.st_mode)) fail(path, "not a regular file");
  if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    fail(path, std::string("group or others may use it (mode ") + mode + "): chmod 600 " + path);
  }
  std::array<char, kMaxFileBytes + 1> text{};
  ssize_t size = 0;
  while (size < static_cast<ssize_t>(text.size())) {
    const ssize_t n = ::read(fd.get(), text.data() + size, text.size() - static_cast<std::size_t>(size));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(path, std::strerror(errno));
    if (n == 0) break;
    size += n;
  }
  const auto wipe = [&text] { sodium_memzero(text.data(), text.size()); };
  if (size > kMaxFileBytes) {
    wipe();
    fail(path, "longer than a key file (" + std::to_string(kHexDigits) + " hex digits)");
  }
  // Whitespace around the digits is allowed (an editor's line end).
  int begin = 0, end = static_cast<int>(size);
  while (begin < end && std::isspace(static_cast<unsigned char>(text[begin])) != 0) ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1])) != 0) --end;
  protocol::MessageKey key{};
  std::size_t decoded = 0;
  const bool ok = end - begin == kHexDigits &&
                  sodium_hex2bin(key.data(), key.size(), text.data() + begin, static_cast<std::size_t>(kHexDigits),
                                 nullptr, &decoded, nullptr) == 0 &&
                  decoded == key.size();
  wipe();
  if (!ok) {
    sodium_memzero(key.data(), key.size());
    fail(path, "expected " + std::to_string(kHexDigits) + " hexadecimal digits (gpmpc-keygen writes such a file)");
  }
  return key;
}

protocol::MessageAuthenticator bus_authenticator(const std::string& path) {
  if (path.empty()) return {};
  protocol::MessageKey key = read_message_key(path);
  protocol::MessageAuthenticator authenticator(key);
  sodium_memzero(key.data(), key.size());
  return authenticator;
}

void write_new_message_key(const std::string& path) {
  const FileDescriptor fd(::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600));
  if (fd.get() < 0) fail(path, std::strerror(errno));
  protocol::MessageKey key = protocol::new_message_key();
  std::array<char, kHexDigits + 2> text{};
  sodium_bin2hex(text.data(), text.size(), key.data(), key.size());
  sodium_memzero(key.data(), key.size());
  text[kHexDigits] = '\n';
  const ssize_t written = ::write(fd.get(), text.data(), kHexDigits + 1);
  sodium_memzero(text.data(), text.size());
  if (written != kHexDigits + 1) fail(path, written < 0 ? std::strerror(errno) : "short write");
  if (::fsync(fd.get()) != 0) fail(path, std::strerror(errno));
}

}  // namespace gpmpc::setup
