#include "util/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>

namespace frameless {

// Opens without blocking (a FIFO's open would wait for a writer) and checks what was opened,
// not what the name pointed to a moment before.
InputFile::InputFile(const std::string& path, size_t max_bytes, const InputLocation& where, std::string_view what,
                     Links links)
    : path_(path), what_(what), where_(where) {
  // "mesh file "x.ply" is ...", or just "is ..." when the location already names the file.
  const bool named = where_.json_path.empty() && where_.file == path_;
  const std::string subject = named ? "" : fmt::format("{} \"{}\" ", what_, path_);
  auto refuse = [&](const std::string& problem) {
    if (fd_ >= 0) ::close(fd_);
    throw UserError(where_, subject + problem);
  };
  fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | (links == Links::refuse ? O_NOFOLLOW : 0));
  if (fd_ < 0 && errno == ENOENT) refuse("does not exist");
  if (fd_ < 0 && errno == ELOOP && links == Links::refuse) refuse("is a symbolic link");
  if (fd_ < 0) refuse(fmt::format("cannot be opened: {}", std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd_, &st) != 0) refuse(fmt::format("cannot be read: {}", std::strerror(errno)));
  if (!S_ISREG(st.st_mode)) refuse("is not a regular file");
  if (uint64_t(st.st_size) > max_bytes)
    refuse(fmt::format("is {} bytes, over the limit of {} bytes", uint64_t(st.st_size), max_bytes));
  size_ = size_t(st.st_size);
}

InputFile::~InputFile() { ::close(fd_); }

void InputFile::read(void* out, size_t bytes) {
  auto* p = static_cast<char*>(out);
  size_t done = 0;
  while (done < bytes) {
    ssize_t n = ::read(fd_, p + done, bytes - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw UserError(where_, fmt::format("cannot read {} \"{}\": {}", what_, path_, std::strerror(errno)));
    if (n == 0) throw UserError(where_, fmt::format("{} \"{}\" ends early", what_, path_));
    done += size_t(n);
  }
  position_ += bytes;
}

std::string InputFile::read_rest() {
  std::string bytes(size_ > position_ ? size_ - position_ : 0, '\0');
  read(bytes.data(), bytes.size());
  return bytes;
}

std::string read_input_file(const std::string& path, size_t max_bytes, const InputLocation& where,
                            std::string_view what, InputFile::Links links) {
  return InputFile(path, max_bytes, where, what, links).read_rest();
}

size_t check_input_file(const std::string& path, size_t max_bytes, const InputLocation& where, std::string_view what) {
  return InputFile(path, max_bytes, where, what).size();
}

}  // namespace frameless
