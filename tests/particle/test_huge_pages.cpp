#include "huge_pages.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <numeric>

using namespace granflow::particle;

// Large arrays come 2 MiB-aligned (what the kernel needs to back them with huge pages), small
// ones from std::allocator; both keep their contents through a vector's growth.
TEST(HugePages, LargeArraysAreAlignedAndKeepTheirContents) {
    constexpr std::size_t huge = HugePageAllocator<double>::kHugePage;
    HugeVector<double> small(100);
    std::iota(small.begin(), small.end(), 0.0);
    HugeVector<double> large(HugePageAllocator<double>::kMinBytes / sizeof(double) + 3);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(large.data()) % huge, 0u);
    std::iota(large.begin(), large.end(), 1.0);
    // Growth reallocates: from small to large, and across two large sizes.
    small.resize(large.size() * 3);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(small.data()) % huge, 0u);
    for (std::size_t i = 0; i < 100; ++i) ASSERT_EQ(small[i], static_cast<double>(i));
    large.resize(large.size() * 2 + 1);
    for (std::size_t i = 0; i < large.size() / 2; ++i)
        ASSERT_EQ(large[i], static_cast<double>(i + 1));
    HugeVector<double> copy = large;
    EXPECT_EQ(copy, large);
    large.clear();
    large.shrink_to_fit();
    EXPECT_EQ(copy.back(), 0.0); // resize value-initialised the new tail
}
