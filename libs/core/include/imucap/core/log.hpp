#pragma once
// The logging seam. A Logger is a small value (a sink pointer, a component name and a level) handed to whatever
// needs to log; there is no global logger. A default-constructed Logger discards everything.

#include <fmt/format.h>

#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace imucap {

enum class LogLevel { Trace = 0, Debug, Info, Warn, Error, Off };

std::string_view toString(LogLevel level) noexcept;
/// Parses "trace", "debug", "info", "warn", "error", "off"; false when unknown.
bool parseLogLevel(std::string_view text, LogLevel& out) noexcept;

/// Where log lines go. Implementations must be safe to call from several threads.
class LogSink {
 public:
  virtual ~LogSink() = default;
  virtual void write(LogLevel level, std::string_view component, std::string_view message) = 0;
};

class Logger {
 public:
  Logger() = default;
  Logger(LogSink* sink, std::string component, LogLevel min_level = LogLevel::Info)
      : sink_(sink), component_(std::move(component)), min_level_(min_level) {}

  /// The same sink and level under another component name ("link", "link.rx", ...).
  Logger child(std::string_view name) const;

  bool enabled(LogLevel level) const { return sink_ != nullptr && level >= min_level_ && level != LogLevel::Off; }
  void setLevel(LogLevel level) { min_level_ = level; }
  LogLevel level() const { return min_level_; }

  template <typename... Args>
  void log(LogLevel level, fmt::format_string<Args...> format, Args&&... args) const {
    if (enabled(level)) sink_->write(level, component_, fmt::format(format, std::forward<Args>(args)...));
  }
  template <typename... Args>
  void trace(fmt::format_string<Args...> f, Args&&... a) const { log(LogLevel::Trace, f, std::forward<Args>(a)...); }
  template <typename... Args>
  void debug(fmt::format_string<Args...> f, Args&&... a) const { log(LogLevel::Debug, f, std::forward<Args>(a)...); }
  template <typename... Args>
  void info(fmt::format_string<Args...> f, Args&&... a) const { log(LogLevel::Info, f, std::forward<Args>(a)...); }
  template <typename... Args>
  void warn(fmt::format_string<Args...> f, Args&&... a) const { log(LogLevel::Warn, f, std::forward<Args>(a)...); }
  template <typename... Args>
  void error(fmt::format_string<Args...> f, Args&&... a) const { log(LogLevel::Error, f, std::forward<Args>(a)...); }

 private:
  LogSink* sink_ = nullptr;
  std::string component_;
  LogLevel min_level_ = LogLevel::Info;
};

/// Writes "12:34:56.789 W link: message" lines to stderr.
class StderrSink final : public LogSink {
 public:
  void write(LogLevel level, std::string_view component, std::string_view message) override;

 private:
  std::mutex mutex_;
};

/// Keeps every line in memory; for tests.
class MemorySink final : public LogSink {
 public:
  struct Line {
    LogLevel level;
    std::string component;
    std::string message;
  };
  void write(LogLevel level, std::string_view component, std::string_view message) override;
  std::vector<Line> lines() const;
  bool contains(std::string_view needle) const;

 private:
  mutable std::mutex mutex_;
  std::vector<Line> lines_;
};

}  // namespace imucap
