#include "imucap/protocol/messages.hpp"

#include "codec_internal.hpp"
#include "imucap/protocol/codec.hpp"

#include <variant>

namespace imucap::protocol {

MessageType typeOf(const Message& message) noexcept {
  return std::visit(
      [](const auto& m) { return internal::messageTypeFor<std::remove_cvref_t<decltype(m)>>(); }, message);
}

std::string_view toString(DecodeError error) noexcept {
  switch (error) {
    case DecodeError::None: return "none";
    case DecodeError::TooShort: return "too short";
    case DecodeError::TooLong: return "too long";
    case DecodeError::BadMagic: return "bad magic";
    case DecodeError::BadVersion: return "bad version";
    case DecodeError::UnknownType: return "unknown type";
    case DecodeError::BadCrc: return "bad crc";
    case DecodeError::BadLength: return "bad length";
    case DecodeError::BadField: return "bad field";
    case DecodeError::WrongType: return "wrong type";
  }
  return "unknown decode error";
}

}  // namespace imucap::protocol
