// Counts heap allocations made on any thread between start() and stop(), to prove that a
// steady-state loop allocates nothing. operator new is replaced for the whole test binary.
#pragma once

namespace teleaid::testing {

class AllocationCounter {
public:
    AllocationCounter();   // starts counting
    ~AllocationCounter();  // stops
    int count() const;
};

}  // namespace teleaid::testing
