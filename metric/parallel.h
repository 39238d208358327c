// Thread count of the library's parallel loops.
#pragma once

#include <exception>

namespace msdm {

/// Number of threads a parallel loop of this library uses for `threads`
/// (<= 0: all cores). Results never depend on it.
int resolve_threads(int threads);

/// Runs a() and b() at once, each on a thread of its own (an OpenMP team of
/// two), and then rethrows the first exception either threw (an exception
/// must not leave an OpenMP region).
template <class A, class B>
void side_by_side(A&& a, B&& b) {
  std::exception_ptr failure[2];
#pragma omp parallel sections num_threads(2)
  {
#pragma omp section
    try {
      a();
    } catch (...) {
      failure[0] = std::current_exception();
    }
#pragma omp section
    try {
      b();
    } catch (...) {
      failure[1] = std::current_exception();
    }
  }
  for (const std::exception_ptr& f : failure)
    if (f) std::rethrow_exception(f);
}

}  // namespace msdm
