// Counts heap allocations, for tests that pin "no allocation in steady state".
//
// Include this header in exactly ONE translation unit of a test executable: it replaces the global
// allocation functions (all of them, so that sanitizer runtimes never pair theirs with ours), counting
// calls while hype_test::counting is true.
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace hype_test {
inline std::atomic<long> allocations{0};
inline std::atomic<bool> counting{false};

/// Counts the allocations made during its lifetime.
class allocation_scope {
public:
    allocation_scope() {
        allocations = 0;
        counting = true;
    }
    ~allocation_scope() { counting = false; }
    allocation_scope(const allocation_scope&) = delete;
    allocation_scope& operator=(const allocation_scope&) = delete;
    [[nodiscard]] long count() const { return allocations.load(); }
};
}  // namespace hype_test

// They pair malloc with free, which GCC's mismatched-new-delete heuristic cannot see through.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t n) {
    if (hype_test::counting.load(std::memory_order_relaxed)) hype_test::allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
    if (hype_test::counting.load(std::memory_order_relaxed)) hype_test::allocations.fetch_add(1, std::memory_order_relaxed);
    return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
