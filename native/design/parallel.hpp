#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace bendit {

// Calls f(i) for i in [0, n) on up to `threads` threads, the caller's among them, each taking
// the next i when done (poses differ in cost); the first exception a call throws is rethrown
// here once all threads have joined. The caller works too: a design evaluation calls this a
// few times, and a finger's design had created 4,291 threads.
template <class F>
void parallel_for(int n, int threads, F&& f) {
  const int nt = std::max(1, std::min(threads, n));
  if (nt == 1) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
  std::vector<std::exception_ptr> errors(nt);
  std::atomic<int> next{0};
  const auto work = [&](int w) {
    try {
      for (int i = next++; i < n; i = next++) f(i);
    } catch (...) {
      errors[w] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < nt; ++w) pool.emplace_back(work, w);
  work(0);
  for (auto& th : pool) th.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace bendit
