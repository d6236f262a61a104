// Internal: reading and writing whole files safely. Reads take only regular files and stop at a
// size cap (a FIFO or /dev/zero never blocks or fills memory); writes go to a fresh temporary
// file created exclusively in the target's folder and renamed over the target, so a crash or an
// error never leaves a half-written file, and a planted symlink or device is never written through.
#pragma once

#include <cstdint>
#include <new>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace eigenskill::util {

// The bytes of a regular file; throws `E` (an Error type) naming `what` and the path.
template <typename E>
std::vector<std::uint8_t> read_file(const std::string& path, const std::string& what, std::uint64_t max_bytes);

// Throws E unless path names a regular file (or nothing) — never a directory, device or FIFO.
template <typename E>
void check_writable_target(const std::string& path, const std::string& what);

// Writes bytes to path atomically (mkstemp in the same folder, fsync unless !durable, rename);
// the target must be a regular file or absent; the temporary is removed on every failure.
template <typename E>
void write_file_atomic(const std::string& path, const void* data, std::size_t size, const std::string& what,
                       bool durable = true);

// A regular file read whole into memory (2 MB aligned, huge pages advised): a model file is parsed where it lies.
class MappedFile {
 public:
  template <typename E>
  static MappedFile open(const std::string& path, const std::string& what, std::uint64_t max_bytes);
  MappedFile(MappedFile&& o) noexcept : data_(o.data_), size_(o.size_), offset_(o.offset_), bytes_(o.bytes_) {
    o.data_ = nullptr, o.size_ = 0;
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  MappedFile& operator=(MappedFile&&) = delete;
  ~MappedFile();
  std::span<const std::uint8_t> bytes() const { return {static_cast<const std::uint8_t*>(data_) + offset_, bytes_}; }

 private:
  MappedFile(void* data, std::size_t size) : data_(data), size_(size) {}
  void* data_ = nullptr;
  std::size_t size_ = 0;              // of the mapping
  std::size_t offset_ = 0, bytes_ = 0;  // where the file's bytes are in it
};

// Memory for large buffers that are filled once at load time: a 2 MB-aligned anonymous mapping
// advised to be backed by transparent huge pages. On this kind of VM a fresh 4 KB page costs
// ~10 µs to fault in (a 1 MB table ~3 ms, more than the rest of a one-shot predict), a huge page
// ~0.1 ms for 2 MB. huge_alloc returns nullptr when the mapping fails; huge_free takes the same size.
void* huge_alloc(std::size_t bytes) noexcept;
void huge_free(void* p, std::size_t bytes) noexcept;

// A std::vector allocator over huge_alloc for buffers of at least 256 KB (smaller ones: operator
// new). resize() leaves new elements uninitialised: the tables are written whole right after.
template <typename T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr std::size_t kMinBytes = std::size_t{1} << 18;
  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_alloc();
    if (n * sizeof(T) < kMinBytes) return static_cast<T*>(::operator new(n * sizeof(T)));
    if (void* p = huge_alloc(n * sizeof(T))) return static_cast<T*>(p);
    throw std::bad_alloc();
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (n * sizeof(T) < kMinBytes) ::operator delete(p);
    else huge_free(p, n * sizeof(T));
  }
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const noexcept { return true; }
};

// Advises the kernel to back [p, p + n) with huge pages and to fault it in now, in one call: a
// fresh multi-MB buffer then costs one system call instead of a page fault per 4 KB (which
// dominate loading a model in a one-shot command). Advice only: ignored where unsupported.
void prefault(void* p, std::size_t n) noexcept;

// True when a and b name the same existing file (device and inode).
bool same_file(const std::string& a, const std::string& b);

}  // namespace eigenskill::util
