// The site of a CommonRoad benchmark id (tools/site.hpp).
#include <gtest/gtest.h>

#include "../../tools/site.hpp"

namespace {

TEST(ToolsSite, TheBenchmarkIdsCountryAndScene) {
    using hype_tools::site_of_benchmark_id;
    EXPECT_EQ(site_of_benchmark_id("USA_US101-3_3_T-1"), "USA_US101");
    EXPECT_EQ(site_of_benchmark_id("USA_Lanker-1_1_T-1"), "USA_Lanker");
    EXPECT_EQ(site_of_benchmark_id("DEU_Ffb-1_2_S-1"), "DEU_Ffb");
    EXPECT_EQ(site_of_benchmark_id("C-DEU_B471-1_1_T-1"), "DEU_B471");  // cooperative: the prefix is no site
    EXPECT_EQ(site_of_benchmark_id("C-USA_US101-30_1_T-1"), "USA_US101");
    EXPECT_EQ(site_of_benchmark_id("scene"), "scene");
    EXPECT_EQ(site_of_benchmark_id("-odd"), "-odd");
    EXPECT_EQ(site_of_benchmark_id("C-"), "C");
}

}  // namespace
