#include "imucap/core/log.hpp"

#include <gtest/gtest.h>

namespace imucap {
namespace {

TEST(Logger, DefaultLoggerDiscards) {
  Logger log;
  EXPECT_FALSE(log.enabled(LogLevel::Error));
  log.error("nothing {}", 1);  // must not crash
}

TEST(Logger, FormatsAndFiltersByLevel) {
  MemorySink sink;
  Logger log(&sink, "link", LogLevel::Info);
  log.debug("hidden {}", 1);
  log.warn("lost {} frames", 3);
  const auto lines = sink.lines();
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].level, LogLevel::Warn);
  EXPECT_EQ(lines[0].component, "link");
  EXPECT_EQ(lines[0].message, "lost 3 frames");
}

TEST(Logger, ChildExtendsComponent) {
  MemorySink sink;
  Logger log(&sink, "link");
  log.child("rx").info("x");
  EXPECT_EQ(sink.lines().at(0).component, "link.rx");
}

TEST(LogLevel, ParsesNames) {
  LogLevel l{};
  EXPECT_TRUE(parseLogLevel("warn", l));
  EXPECT_EQ(l, LogLevel::Warn);
  EXPECT_FALSE(parseLogLevel("loud", l));
}

}  // namespace
}  // namespace imucap
