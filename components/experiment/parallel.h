// f(0) .. f(n - 1) on up to `threads` threads (each takes the next index as it
// finishes one), the results in index order. The experiments' one pool.
#pragma once
#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace nrmc {

template <typename F>
auto ParallelMap(int n, int threads, F f) -> std::vector<decltype(f(0))> {
  std::vector<decltype(f(0))> out(static_cast<size_t>(n));
  std::atomic<int> next{0};
  auto worker = [&]() {
    for (int i = next++; i < n; i = next++) out[static_cast<size_t>(i)] = f(i);
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, std::min(threads, n)); ++t) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  return out;
}

}  // namespace nrmc
