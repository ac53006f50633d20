// A minimal fork-join loop for the CPU reference: splits [0, count) into contiguous chunks,
// one per thread. Each output element must depend only on its own index, so results are
// independent of the thread count.
//
// The chunks run on one persistent pool of worker threads (created on first use, grown to
// the largest thread count asked for, joined at exit), not on threads spawned per call:
// a step makes a handful of these calls, and spawning threads for each cost about as much
// as the averaging itself at 1M vertices. The calling thread runs chunks too and then
// waits only for chunks already taken, so nested or concurrent calls (two deformers on
// two threads) cannot deadlock.
#pragma once

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace simffd::detail {

inline int resolve_threads(int threads) {
    if (threads > 0) return threads;
    unsigned hw = std::thread::hardware_concurrency();
    return hw == 0 ? 1 : int(hw);
}

class ThreadPool {
public:
    // One parallel_for call: `chunks` calls of run(chunk).
    struct Batch {
        void (*run)(const void* fn, std::size_t chunk) = nullptr;
        const void* fn = nullptr;
        std::size_t chunks = 0;
        std::atomic<std::size_t> next{0}, done{0};
        std::mutex m;
        std::condition_variable finished;
        std::exception_ptr error;

        // Runs chunks until none is left; true when it ran the last one.
        void work() {
            for (std::size_t c; (c = next.fetch_add(1)) < chunks;) {
                try {
                    run(fn, c);
                } catch (...) {
                    std::lock_guard lock(m);
                    if (!error) error = std::current_exception();
                }
                if (done.fetch_add(1) + 1 == chunks) {
                    std::lock_guard lock(m);
                    finished.notify_all();
                }
            }
        }
    };

    static ThreadPool& instance() {
        static ThreadPool pool;
        return pool;
    }

    // Runs the batch's chunks on up to `helpers` workers and the calling thread; returns
    // when every chunk has finished, rethrowing the first exception of any.
    void run(const std::shared_ptr<Batch>& batch, std::size_t helpers) {
        {
            std::lock_guard lock(m_);
            while (workers_.size() < helpers && workers_.size() < kMaxWorkers)
                workers_.emplace_back([this] { worker(); });
            for (std::size_t h = 0; h < helpers; ++h) queue_.push_back(batch);
        }
        if (helpers == 1)
            wake_.notify_one();
        else
            wake_.notify_all();
        batch->work();
        {
            std::unique_lock lock(batch->m);
            batch->finished.wait(lock, [&] { return batch->done.load() == batch->chunks; });
        }
        if (batch->error) std::rethrow_exception(batch->error);
    }

    ~ThreadPool() {
        {
            std::lock_guard lock(m_);
            stop_ = true;
        }
        wake_.notify_all();
        for (std::thread& t : workers_) t.join();
    }

private:
    static constexpr std::size_t kMaxWorkers = 256;

    void worker() {
        for (;;) {
            std::shared_ptr<Batch> batch;
            {
                std::unique_lock lock(m_);
                wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
                if (queue_.empty()) return;  // stopping
                batch = std::move(queue_.front());
                queue_.pop_front();
            }
            batch->work();  // nothing left to take: a no-op
        }
    }

    std::mutex m_;
    std::condition_variable wake_;
    std::deque<std::shared_ptr<Batch>> queue_;
    std::vector<std::thread> workers_;
    bool stop_ = false;
};

// fn(begin, end) over contiguous chunks of at least `min_chunk` elements (fewer threads
// than asked when the count is small).
template <class Fn>
void parallel_for(std::size_t count, int threads, std::size_t min_chunk, Fn fn) {
    int n = resolve_threads(threads);
    n = int(std::min<std::size_t>(std::size_t(n), std::max<std::size_t>(1, count / std::max<std::size_t>(min_chunk, 1))));
    if (n <= 1) {
        fn(std::size_t(0), count);
        return;
    }
    const std::size_t chunk = (count + std::size_t(n) - 1) / std::size_t(n);
    struct Work {
        Fn* fn;
        std::size_t count, chunk;
    } work{&fn, count, chunk};
    auto batch = std::make_shared<ThreadPool::Batch>();
    batch->fn = &work;
    batch->chunks = (count + chunk - 1) / chunk;
    batch->run = [](const void* p, std::size_t c) {
        const Work& w = *static_cast<const Work*>(p);
        const std::size_t b = c * w.chunk, e = std::min(w.count, b + w.chunk);
        (*w.fn)(b, e);
    };
    ThreadPool::instance().run(batch, batch->chunks - 1);
}

template <class Fn>  // fn(begin, end)
void parallel_for(std::size_t count, int threads, Fn fn) {
    parallel_for(count, threads, 4096, std::move(fn));
}

}  // namespace simffd::detail
