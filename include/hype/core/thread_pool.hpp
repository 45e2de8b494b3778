#pragma once
/// \file
/// hype::thread_pool: a small fixed pool of worker threads with a blocking parallel_for. The networks
/// (hype/nn) split their rows over one; it has no dependency on them, so any module can use it.
/// With one thread everything runs on the caller; parallel_for hands its callable out by reference
/// (std::function), so a lambda capturing one pointer makes a call allocation-free.

#include <algorithm>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace hype {

/// A small fixed pool of worker threads for parallel_for; with 1 thread everything runs on the caller.
class thread_pool {
public:
    explicit thread_pool(unsigned threads = 1) : n_(std::max(1u, threads)) {
        for (unsigned i = 1; i < n_; ++i) workers_.emplace_back([this, i] { work(i); });
    }
    ~thread_pool() {
        {
            std::lock_guard<std::mutex> lk(m_);
            stop_ = true;
        }
        cv_.notify_all();
        for (auto& w : workers_) w.join();
    }
    thread_pool(const thread_pool&) = delete;
    thread_pool& operator=(const thread_pool&) = delete;

    [[nodiscard]] unsigned size() const noexcept { return n_; }

    /// Calls fn(begin, end) on disjoint ranges covering [0, n), one per thread, and waits.
    void parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t)>& fn) {
        if (n_ == 1 || n < 2) {
            fn(0, n);
            return;
        }
        {
            std::unique_lock<std::mutex> lk(m_);
            job_ = &fn;
            total_ = n;
            pending_ = n_ - 1;
            ++generation_;
        }
        cv_.notify_all();
        run_share(0, fn, n);
        std::unique_lock<std::mutex> lk(m_);
        done_cv_.wait(lk, [this] { return pending_ == 0; });
        job_ = nullptr;
    }

private:
    void run_share(unsigned index, const std::function<void(std::size_t, std::size_t)>& fn, std::size_t n) const {
        const std::size_t b = n * index / n_, e = n * (index + 1) / n_;
        if (e > b) fn(b, e);
    }
    void work(unsigned index) {
        std::size_t seen = 0;
        while (true) {
            const std::function<void(std::size_t, std::size_t)>* job;
            std::size_t n;
            {
                std::unique_lock<std::mutex> lk(m_);
                cv_.wait(lk, [&] { return stop_ || generation_ != seen; });
                if (stop_) return;
                seen = generation_;
                job = job_;
                n = total_;
            }
            run_share(index, *job, n);
            {
                std::lock_guard<std::mutex> lk(m_);
                if (--pending_ == 0) done_cv_.notify_one();
            }
        }
    }

    unsigned n_;
    std::vector<std::thread> workers_;
    std::mutex m_;
    std::condition_variable cv_, done_cv_;
    const std::function<void(std::size_t, std::size_t)>* job_ = nullptr;
    std::size_t total_ = 0, generation_ = 0;
    unsigned pending_ = 0;
    bool stop_ = false;
};

}  // namespace hype
