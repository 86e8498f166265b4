// SpscRing<T>: a bounded lock-free queue between exactly one producer thread and exactly one
// consumer thread (after rigtorp's SPSCQueue).
//
// Contract:
//  - try_push() is called only by the producer, try_pop()/front()/pop() only by the consumer;
//    size() and empty() are estimates from either side.
//  - All storage is allocated in the constructor; push and pop never allocate, lock or block.
//  - An element is constructed in place by try_push and destroyed by pop.
//  - Each index lives on its own cache line, beside a cached copy of the other side's index,
//    so the two threads only share a line when the cached copy runs out.
#pragma once

#include <atomic>
#include <cassert>
#include <cstddef>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>

namespace teleaid {

template <typename T>
class SpscRing {
public:
    // Holds up to `capacity` elements (one extra slot is kept free to tell full from empty).
    explicit SpscRing(std::size_t capacity) : slots_(capacity + 1), storage_(std::allocator<Slot>().allocate(slots_)) {
        assert(capacity >= 1);
    }
    ~SpscRing() {
        while (front()) pop();
        std::allocator<Slot>().deallocate(storage_, slots_);
    }
    SpscRing(const SpscRing&) = delete;
    SpscRing& operator=(const SpscRing&) = delete;

    // Producer: false (and `args` untouched) when full.
    template <typename... Args>
    bool try_push(Args&&... args) noexcept(std::is_nothrow_constructible_v<T, Args&&...>) {
        const std::size_t write = write_.value.load(std::memory_order_relaxed);
        const std::size_t next = write + 1 == slots_ ? 0 : write + 1;
        if (next == read_cache_) {
            read_cache_ = read_.value.load(std::memory_order_acquire);
            if (next == read_cache_) return false;
        }
        new (&storage_[write]) T(std::forward<Args>(args)...);
        write_.value.store(next, std::memory_order_release);
        return true;
    }

    // Consumer: the oldest element, or null when empty. Valid until pop().
    T* front() noexcept {
        const std::size_t read = read_.value.load(std::memory_order_relaxed);
        if (read == write_cache_) {
            write_cache_ = write_.value.load(std::memory_order_acquire);
            if (read == write_cache_) return nullptr;
        }
        return std::launder(reinterpret_cast<T*>(&storage_[read]));
    }

    // Consumer: removes the oldest element; the ring must not be empty.
    void pop() noexcept {
        const std::size_t read = read_.value.load(std::memory_order_relaxed);
        // Keep the cached write index past `read` (pop() may come without a front() before it).
        if (read == write_cache_) write_cache_ = write_.value.load(std::memory_order_acquire);
        assert(write_cache_ != read && "pop() on an empty ring");
        std::launder(reinterpret_cast<T*>(&storage_[read]))->~T();
        read_.value.store(read + 1 == slots_ ? 0 : read + 1, std::memory_order_release);
    }

    // Consumer: moves the oldest element into `out`; false when empty.
    bool try_pop(T& out) noexcept(std::is_nothrow_move_assignable_v<T>) {
        T* f = front();
        if (!f) return false;
        out = std::move(*f);
        pop();
        return true;
    }

    std::size_t size() const noexcept {
        const std::ptrdiff_t d = static_cast<std::ptrdiff_t>(write_.value.load(std::memory_order_acquire)) -
                                 static_cast<std::ptrdiff_t>(read_.value.load(std::memory_order_acquire));
        return static_cast<std::size_t>(d < 0 ? d + static_cast<std::ptrdiff_t>(slots_) : d);
    }
    bool empty() const noexcept { return size() == 0; }
    std::size_t capacity() const noexcept { return slots_ - 1; }

private:
    static constexpr std::size_t kCacheLine = 64;
    struct Slot {
        alignas(T) unsigned char bytes[sizeof(T)];
    };
    struct alignas(kCacheLine) PaddedIndex {
        std::atomic<std::size_t> value{0};
    };

    const std::size_t slots_;
    Slot* const storage_;
    // Producer's line: its index is write_, and it caches the consumer's read_.
    alignas(kCacheLine) PaddedIndex write_;
    alignas(kCacheLine) std::size_t read_cache_ = 0;
    // Consumer's line.
    alignas(kCacheLine) PaddedIndex read_;
    alignas(kCacheLine) std::size_t write_cache_ = 0;
    char padding_[kCacheLine - sizeof(std::size_t)] = {};
};

}  // namespace teleaid
