#include "imucap/core/result.hpp"

#include <gtest/gtest.h>

#include <memory>

namespace imucap {
namespace {

Result<int> parsePositive(int v) {
  if (v <= 0) return makeError(ErrorCode::InvalidArgument, "must be positive");
  return v;
}

TEST(Result, CarriesValueOrError) {
  auto good = parsePositive(3);
  ASSERT_TRUE(good);
  EXPECT_EQ(*good, 3);
  auto bad = parsePositive(-1);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::InvalidArgument);
  EXPECT_EQ(bad.error().describe(), "invalid argument: must be positive");
  EXPECT_EQ(bad.valueOr(7), 7);
}

TEST(Result, HoldsMoveOnlyTypes) {
  Result<std::unique_ptr<int>> r = std::make_unique<int>(5);
  ASSERT_TRUE(r);
  std::unique_ptr<int> p = std::move(r).value();
  EXPECT_EQ(*p, 5);
}

TEST(Result, VoidStatus) {
  Status s = ok();
  EXPECT_TRUE(s);
  Status e = makeError(ErrorCode::Timeout, "no suit");
  EXPECT_FALSE(e);
  EXPECT_EQ(e.error().code, ErrorCode::Timeout);
}

}  // namespace
}  // namespace imucap
