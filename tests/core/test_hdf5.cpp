#include "granflow/io/hdf5.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

using namespace granflow;

TEST(Hdf5, WritesAndReadsBackDatasetsSeriesAndAttributes) {
    const auto path = (std::filesystem::temp_directory_path() /
                       ("granflow_test_" + std::to_string(::getpid()) + ".h5"))
                          .string();
    {
        auto f = h5::File::create(path);
        auto g = f.root().group("a/b");
        g.write("x", std::vector<double>{1, 2, 3, 4, 5, 6}, {2, 3});
        g.write("text", std::string("hello scene"));
        g.attribute("L", 12.5);
        g.attribute("n", std::int64_t{7});
        g.attribute("name", std::string("granflow"));
        g.attribute("boundary", std::vector<std::string>{"periodic", "none"});
        auto s = g.series("frames", {2});
        const double f1[2] = {1, 2}, f2[2] = {3, 4};
        s.append(f1);
        s.append(f2);
    }
    auto f = h5::File::open(path);
    auto g = f.root().group("a/b");
    h5::Dims dims;
    EXPECT_EQ(g.read_doubles("x", &dims), (std::vector<double>{1, 2, 3, 4, 5, 6}));
    EXPECT_EQ(dims, (h5::Dims{2, 3}));
    EXPECT_EQ(g.read_string("text"), "hello scene");
    EXPECT_EQ(g.attribute_double("L"), 12.5);
    EXPECT_EQ(g.attribute_integer("n"), 7);
    EXPECT_EQ(g.attribute_string("name"), "granflow");
    EXPECT_EQ(g.read_doubles("frames", &dims), (std::vector<double>{1, 2, 3, 4}));
    EXPECT_EQ(dims, (h5::Dims{2, 2}));
    EXPECT_TRUE(f.root().exists("a/b/x"));
    EXPECT_FALSE(f.root().exists("a/c"));
    std::filesystem::remove(path);
}

TEST(Hdf5, CorruptOrMissingFileIsAnErrorNamingIt) {
    const auto path = (std::filesystem::temp_directory_path() /
                       ("granflow_corrupt_" + std::to_string(::getpid()) + ".h5"))
                          .string();
    std::ofstream(path) << "not hdf5 at all";
    try {
        h5::File::open(path);
        FAIL();
    } catch (const h5::Error& e) {
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    }
    std::filesystem::remove(path);
    EXPECT_THROW(h5::File::open(path), h5::Error);
}

// Virtual datasets over frames of series (what the XDMF sidecars point at): a frame whole, a
// frame of [N][d] into the first columns of [N][3], and scalar frames as columns; uncovered
// elements read as 0, the mapping survives renaming the file, and a frame that does not fit
// is an error naming both datasets.
TEST(Hdf5, VirtualDatasetsAreFramesOfSeriesInTheSameFile) {
    const auto dir = std::filesystem::temp_directory_path();
    const auto tag = std::to_string(::getpid());
    const auto path = (dir / ("granflow_vds_" + tag + ".h5.tmp")).string();
    const auto moved = (dir / ("granflow_vds_" + tag + ".h5")).string();
    {
        auto f = h5::File::create(path);
        auto root = f.root();
        auto a = root.group("fields/a").series("value", {2, 2});
        auto b = root.group("fields/b").series("value", {2, 2});
        const double a0[4] = {1, 2, 3, 4}, a1[4] = {5, 6, 7, 8}, b0[4] = {9, 10, 11, 12};
        a.append(a0);
        a.append(a1);
        b.append(b0);
        b.append(a0);
        auto v = root.group("xdmf");
        v.write_virtual("a1", {4}, {{"/fields/a/value", 1, 0}});
        v.write_virtual("ab", {4, 3}, {{"/fields/a/value", 0, 0}, {"/fields/b/value", 0, 1}});
        // Frame 1 of a ([2][2]) as two rows of width 2 in columns 1-2 of [2][3].
        v.write_virtual("rows", {2, 3}, {{"/fields/a/value", 1, 1}});
        EXPECT_THROW(v.write_virtual("bad", {3}, {{"/fields/a/value", 0, 0}}), h5::Error);
        EXPECT_THROW(v.write_virtual("late", {4}, {{"/fields/a/value", 2, 0}}), h5::Error);
        try {
            v.write_virtual("missing", {4}, {{"/fields/c/value", 0, 0}});
            ADD_FAILURE() << "a missing source was accepted";
        } catch (const h5::Error& e) {
            EXPECT_NE(std::string(e.what()).find("/fields/c/value"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("/xdmf/missing"), std::string::npos) << e.what();
        }
        f.close();
    }
    std::filesystem::rename(path, moved);
    auto f = h5::File::open(moved);
    auto v = f.root().group("xdmf");
    EXPECT_EQ(v.read_doubles("a1"), (std::vector<double>{5, 6, 7, 8}));
    EXPECT_EQ(v.read_doubles("ab"), (std::vector<double>{1, 9, 0, 2, 10, 0, 3, 11, 0, 4, 12, 0}));
    EXPECT_EQ(v.read_doubles("rows"), (std::vector<double>{0, 5, 6, 0, 7, 8}));
    std::filesystem::remove(moved);
}
