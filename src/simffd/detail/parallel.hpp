// A minimal fork-join loop for the CPU reference: splits [0, count) into contiguous chunks,
// one per thread. Each output element must depend only on its own index, so results are
// independent of the thread count.
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace simffd::detail {

inline int resolve_threads(int threads) {
    if (threads > 0) return threads;
    unsigned hw = std::thread::hardware_concurrency();
    return hw == 0 ? 1 : int(hw);
}

template <class Fn>  // fn(begin, end)
void parallel_for(std::size_t count, int threads, Fn fn) {
    int n = resolve_threads(threads);
    const std::size_t min_chunk = 4096;
    n = int(std::min<std::size_t>(std::size_t(n), std::max<std::size_t>(1, count / min_chunk)));
    if (n <= 1) {
        fn(std::size_t(0), count);
        return;
    }
    std::vector<std::thread> pool;
    std::size_t chunk = (count + std::size_t(n) - 1) / std::size_t(n);
    for (int t = 1; t < n; ++t) {
        std::size_t b = std::size_t(t) * chunk, e = std::min(count, b + chunk);
        if (b < e) pool.emplace_back([=] { fn(b, e); });
    }
    fn(std::size_t(0), std::min(count, chunk));
    for (auto& th : pool) th.join();
}

}  // namespace simffd::detail
