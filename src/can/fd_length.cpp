#include "can/fd_length.hpp"

#include <array>
#include <cstring>
#include <stdexcept>
#include <string>


namespace hil::can {

#if defined(HIL_CAN_STUFF_BMI2)
namespace detail {

__attribute__((target("bmi,bmi2"))) FdStuffCount count_fd_stuff_bmi2(const Frame& frame, unsigned n) {
  return count_fd_stuff_portable(frame, n);
}

namespace {
bool cpu_has_bmi2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
}
}  // namespace

extern const bool kStuffBmi2 = cpu_has_bmi2();

}  // namespace detail
#endif

PhaseBits fd_frame_bits_exact(const Frame& frame, FdFormat format) {
  if (!frame.is_fd() || !frame.is_data()) throw std::invalid_argument("not a CAN FD data frame");
  return fd_data_frame_bits_exact(frame, format);
}

PhaseBits fd_frame_bits(const Frame& frame, LengthMode mode, FdFormat format) {
  if (mode == LengthMode::exact) return fd_frame_bits_exact(frame, format);
  if (!frame.is_fd() || !frame.is_data()) throw std::invalid_argument("not a CAN FD data frame");
  return fd_frame_bits_fixed(frame.extended, fd_dlc_to_length(frame.dlc), frame.brs,
                             mode == LengthMode::worst_case, format);
}

PhaseBits frame_phase_bits(const Frame& frame, LengthMode mode, FdFormat format) {
  if (frame.is_fd()) return fd_frame_bits(frame, mode, format);
  return {frame_bits(frame, mode), 0};
}

FdFormat parse_fd_format(const char* name) {
  if (std::strcmp(name, "iso") == 0) return FdFormat::iso;
  if (std::strcmp(name, "non-iso") == 0) return FdFormat::non_iso;
  throw std::invalid_argument(std::string("unknown CAN FD format '") + name +
                              "': expected iso or non-iso");
}

const char* to_string(FdFormat format) {
  return format == FdFormat::iso ? "iso" : "non-iso";
}

}  // namespace hil::can
