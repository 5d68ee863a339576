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
