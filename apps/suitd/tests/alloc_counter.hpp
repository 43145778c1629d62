#pragma once
// Counts every operator new of the test program (alloc_counter.cpp replaces the global operators): the sample
// path's tests read it before and after the path runs.
#include <cstdint>

namespace imucap::suitd::testing {
std::uint64_t allocationCount();
}
