#pragma once
// Signal codec: physical values <-> payload bytes for the signals of a DBC catalogue.
//
// Decoding follows cantools exactly: the raw bits are taken Intel or Motorola as the DBC
// numbers them (see Signal::start_bit), sign-extended for '-' signals, reinterpreted as
// IEEE 754 for float signals, and physical = raw * factor + offset in double arithmetic.
//
// Encoding: raw = round_half_even((physical - offset) / factor) (Python's round(), as
// cantools uses), written into the bits of the signal; other bits are left as they are.
// Out-of-range values are handled by EncodeOptions::out_of_range:
//   error (default) — EncodeError if the value is outside the signal's [min|max] (when the
//                     DBC gives a range; tolerance |factor| * 1e-6 as cantools) or if the
//                     raw value does not fit the signal's bits;
//   clamp           — the physical value is clamped to [min|max], then the raw value to
//                     what the bits can hold (e.g. 0..255 for 8-bit unsigned).
// NaN is always an error; infinities are errors, or clamped in clamp mode.

#include <cstdint>
#include <initializer_list>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "can/dbc.hpp"
#include "can/frame.hpp"

namespace hil::can {

/// A value that cannot be encoded (out of range, NaN, unknown signal, missing signal).
class EncodeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class OutOfRange : std::uint8_t { error, clamp };

struct EncodeOptions {
  OutOfRange out_of_range = OutOfRange::error;
  /// encode_message: a signal of the active group that is not given takes its
  /// GenSigStartValue (raw), else raw 0. With false, a missing signal is an EncodeError.
  bool fill_missing = true;
};

/// One decoded signal value.
struct SignalValue {
  std::uint64_t bits = 0;  // the signal's bits as on the wire, zero-extended
  /// Integer signals: the raw value (sign-extended when signed; for an unsigned 64-bit
  /// signal with the top bit set this wraps: use `bits`). Float signals: 0.
  std::int64_t raw = 0;
  double physical = 0;  // raw (or the float) * factor + offset
};

/// The signal's bits from `payload`; throws std::invalid_argument if the payload is too
/// short to hold the signal.
std::uint64_t read_bits(const Signal& signal, std::span<const std::uint8_t> payload);
/// The first min(8, size) bytes of `payload` as one little-endian word (byte 0 lowest;
/// missing bytes 0): what bits_of_word reads a payload's signals from.
std::uint64_t payload_word(std::span<const std::uint8_t> payload);
/// The signal's bits from payload_word(payload), without read_bits' check: the caller
/// knows the signal lies within the payload's first 8 bytes (check it with read_bits or
/// decode_message once per frame, then read any signal of the frame this way).
std::uint64_t bits_of_word(const Signal& signal, std::uint64_t word);
/// Writes the low `signal.length` bits of `bits` into `payload`, leaving other bits alone;
/// throws std::invalid_argument if the payload is too short.
void write_bits(const Signal& signal, std::uint64_t bits, std::span<std::uint8_t> payload);

/// Decodes one signal from a payload.
SignalValue decode_signal(const Signal& signal, std::span<const std::uint8_t> payload);
/// Physical value of given raw bits.
double bits_to_physical(const Signal& signal, std::uint64_t bits);
/// The raw bits for a physical value (see the rules above).
std::uint64_t physical_to_bits(const Signal& signal, double physical,
                               const EncodeOptions& options = {});
/// Encodes one signal into a payload.
void encode_signal(const Signal& signal, double physical, std::span<std::uint8_t> payload,
                   const EncodeOptions& options = {});

/// Smallest and largest raw integer the signal's bits can hold (as doubles: exact up to 2^53).
double raw_min(const Signal& signal);
double raw_max(const Signal& signal);

struct DecodedSignal {
  const Signal* signal = nullptr;
  SignalValue value;
};

/// Decodes every signal present in the payload: all plain signals, the multiplexor, and
/// the multiplexed signals whose value matches the multiplexor's. Clears `out` first (so a
/// reused vector does not allocate per frame).
void decode_message(const Message& message, std::span<const std::uint8_t> payload,
                    std::vector<DecodedSignal>& out);
std::vector<DecodedSignal> decode_message(const Message& message,
                                          std::span<const std::uint8_t> payload);

/// Builds a data frame of `message` (its id, format and DLC) from physical values by
/// signal name. For a multiplexed message the multiplexor's value must be given (or comes
/// from fill_missing) and selects the group; a given signal outside that group, or a name
/// the message does not have, is an EncodeError.
Frame encode_message(const Message& message, const std::map<std::string, double, std::less<>>& physical,
                     const EncodeOptions& options = {});

/// encode_message with the signal layout resolved once: the signals are named when the
/// encoder is built, and each encode() takes their physical values by position, in that
/// order. For the same values it builds the frame encode_message builds (the same bits,
/// the same errors in the same order), without a lookup by name or an allocation per
/// frame. The message must outlive the encoder.
class MessageEncoder {
 public:
  MessageEncoder() = default;
  /// EncodeError if the message has no signal of a name, or a name is given twice.
  MessageEncoder(const Message& message, std::span<const std::string_view> signals,
                 const EncodeOptions& options = {});
  MessageEncoder(const Message& message, std::initializer_list<std::string_view> signals,
                 const EncodeOptions& options = {})
      : MessageEncoder(message, std::span<const std::string_view>(signals.begin(), signals.size()), options) {}

  /// `values[i]` is the physical value of the i-th signal named at construction;
  /// std::invalid_argument if the count differs.
  Frame encode(std::span<const double> values) const;
  Frame encode(std::initializer_list<double> values) const {
    return encode(std::span<const double>(values.begin(), values.size()));
  }

  const Message* message() const { return message_; }
  /// The number of values encode() takes.
  std::size_t size() const { return given_; }

 private:
  /// One signal of the message, in the message's order, with its place in the payload as
  /// a 64-bit little-endian word: the payload's bits = (word & keep) | place(bits).
  struct Slot {
    const Signal* signal = nullptr;
    int value = -1;              // index into encode()'s values; -1: not given
    bool fits = true;            // false: write_bits would refuse it (thrown when written)
    bool motorola = false;
    unsigned shift = 0;          // of the signal's LSB in the little- or big-endian word
    std::uint64_t mask = 0;      // the signal's low `length` bits
    std::uint64_t fill = 0;      // the bits of a signal not given (its start value)
    bool fill_computed = true;   // false: `fill` is computed when needed (float signals)
  };
  const Message* message_ = nullptr;
  EncodeOptions options_;
  std::vector<Slot> slots_;
  int mux_ = -1;  // the slot of the top multiplexor, -1: none
  std::size_t given_ = 0;
};

}  // namespace hil::can
