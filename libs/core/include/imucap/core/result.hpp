#pragma once
// Result<T>: a value or an Error, returned instead of throwing across imucap's layers.

#include <cassert>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>

namespace imucap {

/// Broad classes of failure. The C ABI maps each one to a negative error code.
enum class ErrorCode {
  InvalidArgument,  ///< a caller passed something out of range or malformed
  NotFound,         ///< a device, file, node or key does not exist
  Timeout,          ///< nothing arrived in time
  Io,               ///< the OS refused a read, write, bind or connect
  Protocol,         ///< the peer sent something the wire format does not allow
  Corrupt,          ///< stored data failed a checksum or a structural check
  Unsupported,      ///< a version, rate or feature this build cannot handle
  Busy,             ///< the resource is taken (a suit claimed by another host, ...)
  Ambiguous,        ///< more than one candidate where exactly one is needed
  Cancelled,        ///< the operation was stopped on request
  Internal,         ///< a broken invariant inside imucap
};

std::string_view toString(ErrorCode code) noexcept;

struct Error {
  ErrorCode code = ErrorCode::Internal;
  std::string message;

  /// "timeout: no announce from suit 42 within 5 s"
  std::string describe() const;
};

inline Error makeError(ErrorCode code, std::string message) { return Error{code, std::move(message)}; }

template <typename T>
class [[nodiscard]] Result {
  static_assert(!std::is_same_v<std::remove_cvref_t<T>, Error>, "Result<Error> is not meaningful");

 public:
  Result(const T& value) : v_(std::in_place_index<0>, value) {}                     // NOLINT(implicit)
  Result(T&& value) : v_(std::in_place_index<0>, std::move(value)) {}               // NOLINT(implicit)
  Result(Error error) : v_(std::in_place_index<1>, std::move(error)) {}             // NOLINT(implicit)
  template <typename U, typename = std::enable_if_t<std::is_constructible_v<T, U&&> &&
                                                    !std::is_same_v<std::remove_cvref_t<U>, T> &&
                                                    !std::is_same_v<std::remove_cvref_t<U>, Error>>>
  Result(U&& value) : v_(std::in_place_index<0>, T(std::forward<U>(value))) {}      // NOLINT(implicit)

  bool hasValue() const noexcept { return v_.index() == 0; }
  explicit operator bool() const noexcept { return hasValue(); }

  T& value() & { assert(hasValue()); return std::get<0>(v_); }
  const T& value() const& { assert(hasValue()); return std::get<0>(v_); }
  T&& value() && { assert(hasValue()); return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const Error& error() const& { assert(!hasValue()); return std::get<1>(v_); }
  Error&& error() && { assert(!hasValue()); return std::get<1>(std::move(v_)); }

  template <typename U>
  T valueOr(U&& fallback) const& { return hasValue() ? value() : static_cast<T>(std::forward<U>(fallback)); }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT(implicit)

  bool hasValue() const noexcept { return ok_; }
  explicit operator bool() const noexcept { return ok_; }
  const Error& error() const& { assert(!ok_); return error_; }
  Error&& error() && { assert(!ok_); return std::move(error_); }

 private:
  Error error_{};
  bool ok_ = true;
};

using Status = Result<void>;
inline Status ok() { return {}; }

}  // namespace imucap
