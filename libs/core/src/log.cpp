#include "imucap/core/log.hpp"

#include <chrono>
#include <cstdio>
#include <ctime>

namespace imucap {

std::string_view toString(LogLevel level) noexcept {
  switch (level) {
    case LogLevel::Trace: return "trace";
    case LogLevel::Debug: return "debug";
    case LogLevel::Info: return "info";
    case LogLevel::Warn: return "warn";
    case LogLevel::Error: return "error";
    case LogLevel::Off: return "off";
  }
  return "?";
}

bool parseLogLevel(std::string_view text, LogLevel& out) noexcept {
  for (LogLevel l : {LogLevel::Trace, LogLevel::Debug, LogLevel::Info, LogLevel::Warn, LogLevel::Error, LogLevel::Off}) {
    if (text == toString(l)) {
      out = l;
      return true;
    }
  }
  return false;
}

Logger Logger::child(std::string_view name) const {
  std::string component = component_.empty() ? std::string(name) : component_ + "." + std::string(name);
  return Logger(sink_, std::move(component), min_level_);
}

void StderrSink::write(LogLevel level, std::string_view component, std::string_view message) {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const std::time_t t = system_clock::to_time_t(now);
  const auto ms = duration_cast<milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  localtime_r(&t, &tm);
  static constexpr char kLetters[] = {'T', 'D', 'I', 'W', 'E', 'O'};
  const char letter = kLetters[static_cast<int>(level)];
  std::lock_guard lock(mutex_);
  // A leading \r clears a live status line that may be on the terminal.
  std::fprintf(stderr, "%02d:%02d:%02d.%03d %c %.*s: %.*s\n", tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms),
               letter, static_cast<int>(component.size()), component.data(), static_cast<int>(message.size()),
               message.data());
}

void MemorySink::write(LogLevel level, std::string_view component, std::string_view message) {
  std::lock_guard lock(mutex_);
  lines_.push_back(Line{level, std::string(component), std::string(message)});
}

std::vector<MemorySink::Line> MemorySink::lines() const {
  std::lock_guard lock(mutex_);
  return lines_;
}

bool MemorySink::contains(std::string_view needle) const {
  std::lock_guard lock(mutex_);
  for (const auto& l : lines_) {
    if (l.message.find(needle) != std::string::npos) return true;
  }
  return false;
}

}  // namespace imucap
