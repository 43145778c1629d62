// Numeric command-line options over the built binary: NaN, infinity, huge and negative numbers are refused with the
// option's name and range, for every numeric option of every command (read from each command's --help, so that an
// option added without a range check fails here).

#include "child_process.hpp"

#include "../options.hpp"

#include <gtest/gtest.h>

#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace imucap {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;

constexpr const char* kImucap = IMUCAP_CLI_PATH;

struct Ran {
  std::optional<int> code;
  std::string out;
  std::string err;
};

class CliOptions : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("imucap_cli_options_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  /// Runs imucap with `args`; a refused option ends it at once, anything else is killed after `within`.
  Ran run(const std::vector<std::string>& args, std::chrono::milliseconds within = 10s) {
    ChildProcess child(kImucap, args, dir_, "child");
    Ran ran;
    ran.code = child.wait(within);
    if (!ran.code) child.kill();
    ran.out = child.out();
    ran.err = child.err();
    return ran;
  }
  /// The subcommand names listed under "Subcommands:" of `args --help`.
  std::vector<std::string> subcommands(std::vector<std::string> args) {
    args.push_back("--help");
    const Ran help = run(args);
    std::vector<std::string> names;
    std::istringstream lines(help.out);
    bool in_list = false;
    for (std::string line; std::getline(lines, line);) {
      if (line.rfind("Subcommands:", 0) == 0) {
        in_list = true;
        continue;
      }
      if (!in_list) continue;
      if (line.empty() || line[0] != ' ') break;
      std::istringstream words(line);
      std::string name;
      words >> name;
      names.push_back(name);
    }
    return names;
  }

  std::filesystem::path dir_;
};

struct NumericOption {
  std::vector<std::string> command;
  std::string name;
  std::string type;      ///< FLOAT, INT or UINT
  std::string checked;   ///< the rest of the --help line after the type: ":in [...] ...", ":{...} ...", ":HZ ..."
};

std::string joined(const std::vector<std::string>& words) {
  std::string text;
  for (const auto& w : words) text += (text.empty() ? "" : " ") + w;
  return text;
}

// Every value is tried in its own imucap process. The -O0 sanitizer build starts one in about half a second (the
// release build in 20 ms), so there it tries NaN, the value the faults were seen with first; the optimised builds
// (release, ThreadSanitizer) try all five on every option.
#ifdef IMUCAP_SLOW_BUILD
constexpr const char* kBadValues[] = {"nan"};
#else
constexpr const char* kBadValues[] = {"nan", "inf", "-inf", "1e308", "-1"};
#endif

TEST_F(CliOptions, EveryNumericOptionOfEveryCommandRefusesNanInfinityHugeAndNegativeNumbers) {
  std::vector<std::vector<std::string>> commands;
  for (const auto& name : subcommands({})) {
    const auto nested = subcommands({name});
    if (nested.empty()) {
      commands.push_back({name});
    } else {
      for (const auto& sub : nested) commands.push_back({name, sub});
    }
  }
  ASSERT_GE(commands.size(), 15u) << "the command list was not read from --help";

  const std::regex option_line(R"(^\s+(?:-\w,)?(--[A-Za-z0-9-]+)\s+(FLOAT|INT|UINT)(.*)$)");
  std::vector<NumericOption> options;
  for (const auto& command : commands) {
    auto args = command;
    args.push_back("--help");
    const Ran help = run(args);
    ASSERT_EQ(help.code, 0) << joined(command) << ": " << help.err;
    std::istringstream lines(help.out);
    for (std::string line; std::getline(lines, line);) {
      std::smatch m;
      if (std::regex_search(line, m, option_line)) options.push_back({command, m[1], m[2], m[3]});
    }
  }
  // The commands with durations, timeouts, ports, rates and probabilities are among them.
  std::set<std::string> seen;
  for (const auto& o : options) seen.insert(joined(o.command) + " " + o.name);
  for (const char* expected : {"sim --duration", "sim --loss", "sim --seed", "demo --duration", "demo --port",
                               "run --find-timeout", "run --duration", "discover --timeout", "record --duration",
                               "soak --duration", "replay --speed", "export --fps", "serve --height",
                               "eval sim --duration"}) {
    EXPECT_TRUE(seen.count(expected)) << expected << " not found in the --help of its command";
  }

  for (const auto& o : options) {
    const std::string where = joined(o.command) + " " + o.name + " (" + o.type + o.checked.substr(0, 40) + ")";
    // The range is in --help: a floating option shows "in [min, max]" (or "(min, max]"); an integer one a check.
    if (o.type == "FLOAT") {
      EXPECT_TRUE(o.checked.rfind(":in [", 0) == 0 || o.checked.rfind(":in (", 0) == 0) << where;
    } else {
      EXPECT_TRUE(!o.checked.empty() && o.checked[0] == ':') << where;
    }
    for (const char* value : kBadValues) {
      auto args = o.command;
      args.push_back(o.name + "=" + value);
      const Ran ran = run(args);
      ASSERT_TRUE(ran.code) << where << " = " << value << " was accepted: the command started";
      EXPECT_EQ(*ran.code, 2) << where << " = " << value << "\n" << ran.err;
      EXPECT_NE(ran.err.find(o.name), std::string::npos) << where << " = " << value << ": " << ran.err;
    }
  }
}

TEST_F(CliOptions, DurationsAndTimeoutsOutOfRangeAreRefusedNamingTheOptionAndItsRange) {
  const std::vector<std::vector<std::string>> cases = {
      {"sim", "--duration"},     {"demo", "--duration"},       {"run", "--duration"},
      {"run", "--find-timeout"}, {"discover", "--timeout"},    {"record", "OUT.imucap", "--duration"},
      {"record", "OUT.imucap", "--find-timeout"},              {"soak", "--duration"},
      {"serve", "--duration"},   {"sim", "--disconnect-after"}};
  for (const auto& c : cases) {
    for (const char* value : {"nan", "inf", "1e308", "-1", "604801"}) {
      std::vector<std::string> args(c.begin(), c.end() - 1);
      args.push_back(c.back() + "=" + value);
      const Ran ran = run(args);
      const std::string where = joined(args);
      ASSERT_TRUE(ran.code) << where << ": the command started";
      EXPECT_EQ(*ran.code, 2) << where << "\n" << ran.err;
      EXPECT_NE(ran.err.find(c.back() + ": '" + value + "' is not a number in"), std::string::npos)
          << where << ": " << ran.err;
      EXPECT_NE(ran.err.find("604800]"), std::string::npos) << where << ": " << ran.err;
    }
  }
  // Network cuts and dropouts of the simulator carry durations too.
  for (const char* bad : {"nan:1", "1:inf", "1e308:1", "1:-1"}) {
    const Ran ran = run({"sim", std::string("--cut=") + bad});
    ASSERT_TRUE(ran.code) << bad;
    EXPECT_EQ(*ran.code, 2) << bad;
    EXPECT_NE(ran.err.find("--cut"), std::string::npos) << ran.err;
  }
  const Ran dropout = run({"sim", "--dropout=3:1:nan"});
  ASSERT_TRUE(dropout.code);
  EXPECT_EQ(*dropout.code, 2);
  EXPECT_NE(dropout.err.find("--dropout"), std::string::npos) << dropout.err;
}

TEST_F(CliOptions, AValueInRangeStillWorks) {
  // The longest allowed wait is accepted (and ends on a signal like any other); a short one ends on its own.
  const std::string port = std::to_string(testing::freeUdpPort());
  const Ran discover = run({"discover", "--timeout", "0.3", "--discovery-port", port, "--bind", "127.0.0.1"});
  ASSERT_TRUE(discover.code);
  EXPECT_NE(*discover.code, 2) << discover.err;
  ChildProcess sim(kImucap, {"sim", "--duration", "604800", "--no-broadcast", "--no-flash", "--discovery-port", port},
                   dir_, "sim");
  EXPECT_FALSE(sim.wait(1500ms)) << "sim --duration 604800 ended at once: " << sim.err();
  const auto code = sim.terminate();
  ASSERT_TRUE(code);
  EXPECT_EQ(*code, 0) << sim.err();
}

TEST_F(CliOptions, TheFieldDisturbancesAreCheckedBeforeAnythingRuns) {
  struct Case {
    std::vector<std::string> args;
    const char* says;
  };
  const std::vector<Case> cases = {
      {{"eval", "sim", "--field-gradient", "101"}, "--field-gradient"},
      {{"eval", "sim", "--magnet", "1,2"}, "expected 3 numbers"},
      {{"eval", "sim", "--magnet", "1,2,x"}, "expected X,Y,Z"},
      {{"eval", "sim", "--disturb-calibration"}, "--disturb-calibration needs --magnet or --field-gradient"},
      {{"eval", "sim", "--hinges", "maybe"}, "--hinges"},
      {{"sim", "--motion", "still", "--field-gradient", "5", "--no-broadcast", "--no-flash"},
       "--field-gradient need a body motion"},
  };
  for (const Case& c : cases) {
    const Ran ran = run(c.args);
    ASSERT_TRUE(ran.code) << joined(c.args) << ": the command started";
    EXPECT_NE(*ran.code, 0) << joined(c.args);
    EXPECT_NE(ran.err.find(c.says), std::string::npos) << joined(c.args) << ": " << ran.err;
  }
}

TEST(DurationOf, HoldsTheLongestAllowedValueAndClampsTheRest) {
  EXPECT_EQ(app::durationOf(app::kMaxSeconds), std::chrono::seconds(7 * 24 * 3600));
  EXPECT_EQ(app::durationOf(0.25), std::chrono::milliseconds(250));
  EXPECT_EQ(app::durationOf(1e308), std::chrono::seconds(7 * 24 * 3600));
  EXPECT_EQ(app::durationOf(std::nan("")), Duration::zero());
  EXPECT_EQ(app::durationOf(-5.0), Duration::zero());
}

}  // namespace
}  // namespace imucap
