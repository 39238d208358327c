// The tool's allocation policy, for the tool and the benchmarks (which time
// what the tool does): glibc's mmap threshold fixed, and large blocks marked
// for transparent huge pages. Neither changes a byte of any result.
//
// 1. Blocks of 128 KiB and more always get a mapping of their own, given back
//    to the system when freed. glibc's default raises that threshold to the
//    size of the first such block freed (loading frees several), after which
//    the metric's arrays were carved from the heap around the holes loading
//    left: a peak of 236.7 MiB for `compare` on the 438k dragon pair, 213.4
//    MiB with the threshold fixed (bench/RESULTS.md).
//
// 2. The replaceable global operator new and delete of the C++ standard: the
//    same malloc and free, plus a hint to the kernel that blocks of 2 MiB and
//    more may be backed by transparent huge pages. The arrays are touched for
//    the first time right after they are allocated, and every first touch of
//    a 4 KiB page is a page fault. Where faults are dear (a virtual machine:
//    about 10 us each on the machine of bench/RESULTS.md, so 250 ms for 100
//    MiB) they were 15 % of a `compare` of the 112k dragon pair, loading
//    included. A block of 2 MiB pages faults once per 2 MiB. Debian sets
//    transparent huge pages to `madvise`: only ranges so marked get them.
//    MSDM_HUGE_PAGES=0 in the environment turns the hint off. Not built with
//    the sanitizers (they bring their own allocation functions).
//
// The library does neither itself: how a program allocates is the program's
// choice.
#include <sys/mman.h>

#include <cstdlib>  // before the test of __GLIBC__, which it defines
#include <cstring>
#include <new>
#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace {

#ifdef __GLIBC__
[[maybe_unused]] const bool mmap_threshold_fixed = mallopt(M_MMAP_THRESHOLD, 128 * 1024) == 1;
#endif

}  // namespace

#if !defined(__SANITIZE_ADDRESS__)

namespace {

constexpr std::size_t kHugePage = std::size_t(2) << 20;
// A smaller block holds no whole huge page.
constexpr std::size_t kAdviseFrom = kHugePage;

bool hint_on() {
  static const bool on = [] {
    const char* v = std::getenv("MSDM_HUGE_PAGES");
    return !(v && std::strcmp(v, "0") == 0);
  }();
  return on;
}

void* allocate(std::size_t n) {
  const bool huge = n >= kAdviseFrom && hint_on();
  for (;;) {
    void* p = nullptr;
    if (!huge) {
      p = std::malloc(n ? n : 1);
    } else if (posix_memalign(&p, kHugePage, n) == 0) {
      // Starting on a huge page, the block holds n / 2 MiB whole ones: marked
      // before anything touches them (a hint: a refusal changes nothing). The
      // rest, under 2 MiB, stays in small pages (no memory beyond the block).
      madvise(p, n & ~std::size_t(kHugePage - 1), MADV_HUGEPAGE);
    } else {
      p = nullptr;
    }
    if (p) return p;
    std::new_handler handler = std::get_new_handler();
    if (!handler) throw std::bad_alloc();
    handler();
  }
}

}  // namespace

void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

#endif
