// Safe whole-file I/O (see files.hpp).
#include "files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "eigenskill/error.hpp"

namespace eigenskill::util {
namespace {
std::string reason() { return std::strerror(errno); }

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};
}  // namespace

namespace {
// Opens path read-only and checks it is a regular file of at most max_bytes; returns fd and size.
// A C path ends at its first NUL byte: "a.esk\0x" would silently name "a.esk".
template <typename E>
void check_no_nul(const std::string& path, const std::string& what) {
  if (path.find('\0') != std::string::npos)
    throw E(what + " '" + path.substr(0, path.find('\0')) + "…': the name contains a NUL byte");
}

template <typename E>
std::uint64_t open_regular(const std::string& path, const std::string& what, std::uint64_t max_bytes, Fd& f) {
  check_no_nul<E>(path, what);
  f.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);  // O_NONBLOCK: a FIFO must not block the open
  if (f.fd < 0) throw E(what + " '" + path + "': cannot open (" + reason() + ")");
  struct stat st{};
  if (::fstat(f.fd, &st) != 0) throw E(what + " '" + path + "': cannot stat (" + reason() + ")");
  if (S_ISDIR(st.st_mode)) throw E(what + " '" + path + "': is a folder, not a file");
  if (!S_ISREG(st.st_mode)) throw E(what + " '" + path + "': not a regular file (a device, FIFO or socket)");
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > max_bytes)
    throw E(what + " '" + path + "': " + std::to_string(size) + " bytes, over the limit of " + std::to_string(max_bytes));
  return size;
}
}  // namespace

namespace {
constexpr std::size_t kHuge = std::size_t{1} << 21;
std::size_t huge_round(std::size_t bytes) { return (bytes + kHuge - 1) / kHuge * kHuge; }
}  // namespace

// (MappedFile keeps its own 2 MB-aligned reservation, untrimmed: reading the file into a trimmed
// huge_alloc mapping measured ~2 ms slower per one-shot predict on this VM, A/B over 3 rounds.)
void* huge_alloc(std::size_t bytes) noexcept {
  if (bytes == 0 || bytes > (std::size_t{1} << 46)) return nullptr;
  const std::size_t size = huge_round(bytes), reserved = size + kHuge;  // room to start on a 2 MB boundary
  void* base = ::mmap(nullptr, reserved, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (base == MAP_FAILED) return nullptr;
  const auto b = reinterpret_cast<std::uintptr_t>(base), p = (b + kHuge - 1) & ~(kHuge - 1);
  if (p > b) ::munmap(base, p - b);  // keep exactly [p, p + size)
  if (b + reserved > p + size) ::munmap(reinterpret_cast<void*>(p + size), b + reserved - p - size);
  ::madvise(reinterpret_cast<void*>(p), size, MADV_HUGEPAGE);  // advice only: fine if refused
  return reinterpret_cast<void*>(p);
}

void huge_free(void* p, std::size_t bytes) noexcept {
  if (p) ::munmap(p, huge_round(bytes));
}

template <typename E>
MappedFile MappedFile::open(const std::string& path, const std::string& what, std::uint64_t max_bytes) {
  Fd f;
  const std::uint64_t size = open_regular<E>(path, what, max_bytes, f);
  if (size == 0) return MappedFile(nullptr, 0);
  // Read into anonymous memory backed by transparent huge pages where the kernel allows them: a
  // model of a few MB then costs a couple of page faults instead of a thousand (the one-shot
  // predict is dominated by them), and a file changed on disk cannot change the bytes under us.
  const std::size_t n = static_cast<std::size_t>(size), huge = std::size_t{1} << 21;
  const std::size_t reserved = (n + huge - 1) / huge * huge + huge;  // room to start on a 2 MB boundary
  void* base = ::mmap(nullptr, reserved, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (base == MAP_FAILED)
    throw E(what + " '" + path + "': cannot allocate " + std::to_string(n) + " bytes (" + reason() + ")");
  MappedFile m(base, reserved);
  void* p = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(base) + huge - 1) & ~(huge - 1));
  m.offset_ = static_cast<std::size_t>(static_cast<char*>(p) - static_cast<char*>(base));
  m.bytes_ = n;
  ::madvise(p, reserved - m.offset_, MADV_HUGEPAGE);  // advice only: fine if refused
  for (std::size_t got = 0; got < n;) {
    const ssize_t r = ::read(f.fd, static_cast<char*>(p) + got, n - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw E(what + " '" + path + "': read failed (" + reason() + ")");
    if (r == 0) throw E(what + " '" + path + "': the file shrank while it was read");
    got += static_cast<std::size_t>(r);
  }
  return m;
}

MappedFile::~MappedFile() {
  if (data_) ::munmap(data_, size_);
}

template <typename E>
std::vector<std::uint8_t> read_file(const std::string& path, const std::string& what, std::uint64_t max_bytes) {
  Fd f;
  const std::uint64_t size = open_regular<E>(path, what, max_bytes, f);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  std::size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t r = ::read(f.fd, bytes.data() + got, bytes.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw E(what + " '" + path + "': read failed (" + reason() + ")");
    if (r == 0) break;  // shrank while reading
    got += static_cast<std::size_t>(r);
  }
  bytes.resize(got);
  return bytes;
}

template <typename E>
void check_writable_target(const std::string& path, const std::string& what) {
  check_no_nul<E>(path, what);
  struct stat st{};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    throw E(what + " '" + path + "': cannot inspect the target (" + reason() + ")");
  }
  if (S_ISDIR(st.st_mode)) throw E(what + " '" + path + "': is a folder; give a file name");
  if (S_ISLNK(st.st_mode)) throw E(what + " '" + path + "': is a symbolic link; give the real file name");
  if (!S_ISREG(st.st_mode)) throw E(what + " '" + path + "': exists and is not a regular file (a device, FIFO or socket)");
}

namespace {
// Temporaries `.NAME.eigenskill-XXXXXX` that a killed writer left (review 2: 4–5 MB each after SIGKILL during
// train). A live writer holds an exclusive flock on its temporary; one nobody holds is stale.
void remove_stale_temporaries(const std::filesystem::path& dir, const std::string& stem) {
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() != stem.size() + 6 || name.compare(0, stem.size(), stem) != 0) continue;
    Fd t;
    t.fd = ::open(it->path().c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
    struct stat st{};
    if (t.fd < 0 || ::fstat(t.fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_uid != ::geteuid()) continue;
    if (::flock(t.fd, LOCK_EX | LOCK_NB) == 0) ::unlink(it->path().c_str());
  }
}
}  // namespace

template <typename E>
void write_file_atomic(const std::string& path, const void* data, std::size_t size, const std::string& what,
                       bool durable) {
  check_writable_target<E>(path, what);
  const std::filesystem::path target(path);
  const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  const std::string stem = "." + target.filename().string() + ".eigenskill-";  // never a user's own .NAME.backup
  remove_stale_temporaries(dir, stem);
  std::string tmpl = (dir / (stem + "XXXXXX")).string();
  Fd f;
  f.fd = ::mkstemp(tmpl.data());  // O_CREAT | O_EXCL in the target's folder: never follows a planted link
  if (f.fd < 0) throw E(what + " '" + path + "': cannot create a file in '" + dir.string() + "' (" + reason() + ")");
  ::flock(f.fd, LOCK_EX);  // held until this process closes it or dies: the mark of a live writer
  auto fail = [&](const std::string& why) {
    ::unlink(tmpl.c_str());
    throw E(what + " '" + path + "': " + why);
  };
  const auto* p = static_cast<const std::uint8_t*>(data);
  for (std::size_t done = 0; done < size;) {
    const ssize_t w = ::write(f.fd, p + done, size - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) fail("write failed (" + reason() + "; disk full?)");
    done += static_cast<std::size_t>(w);
  }
  if (::fchmod(f.fd, 0644) != 0 || (durable && ::fsync(f.fd) != 0)) fail("cannot finish the file (" + reason() + ")");
  ::close(f.fd);
  f.fd = -1;
  if (::rename(tmpl.c_str(), path.c_str()) != 0) fail("cannot rename the finished file into place (" + reason() + ")");
}

void prefault(void* p, std::size_t n) noexcept {
  const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
  const auto lo = reinterpret_cast<std::uintptr_t>(p) & ~(page - 1);
  const auto hi = (reinterpret_cast<std::uintptr_t>(p) + n + page - 1) & ~(page - 1);
  if (n < (std::size_t{1} << 18)) return;  // small buffers: not worth a system call
  ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
#ifdef MADV_POPULATE_WRITE
  ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_POPULATE_WRITE);
#endif
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa{}, sb{};
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

#define EIGENSKILL_FILES_FOR(E)                                                                                    \
  template std::vector<std::uint8_t> read_file<E>(const std::string&, const std::string&, std::uint64_t);        \
  template void check_writable_target<E>(const std::string&, const std::string&);                                \
  template void write_file_atomic<E>(const std::string&, const void*, std::size_t, const std::string&, bool);      \
  template MappedFile MappedFile::open<E>(const std::string&, const std::string&, std::uint64_t);
EIGENSKILL_FILES_FOR(Error)
EIGENSKILL_FILES_FOR(ImageError)
EIGENSKILL_FILES_FOR(DatasetError)
EIGENSKILL_FILES_FOR(ModelFileError)
#undef EIGENSKILL_FILES_FOR

}  // namespace eigenskill::util
