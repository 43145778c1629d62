#include "imucap/core/result.hpp"

namespace imucap {

std::string_view toString(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::InvalidArgument: return "invalid argument";
    case ErrorCode::NotFound: return "not found";
    case ErrorCode::Timeout: return "timeout";
    case ErrorCode::Io: return "i/o error";
    case ErrorCode::Protocol: return "protocol error";
    case ErrorCode::Corrupt: return "corrupt data";
    case ErrorCode::Unsupported: return "unsupported";
    case ErrorCode::Busy: return "busy";
    case ErrorCode::Ambiguous: return "ambiguous";
    case ErrorCode::Cancelled: return "cancelled";
    case ErrorCode::Internal: return "internal error";
  }
  return "unknown error";
}

std::string Error::describe() const {
  std::string out(toString(code));
  if (!message.empty()) {
    out += ": ";
    out += message;
  }
  return out;
}

}  // namespace imucap
