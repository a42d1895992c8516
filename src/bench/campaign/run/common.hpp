#pragma once
// Units and names every part of a scenario run (bench/campaign/run/) and every criterion
// (bench/campaign/criteria/) share.

#include <limits>

#include "can/frame.hpp"
#include "can/pcapng.hpp"

namespace hil::bench::run {

using can::TimeNs;
inline constexpr TimeNs kMs = 1'000'000;
inline constexpr TimeNs kS = 1'000'000'000;
inline constexpr double kInf = std::numeric_limits<double>::infinity();
/// The interface name of the bench's traces (candump and pcapng).
inline constexpr const char* kInterface = "agv";
/// The bench's pcapng files carry no shb_userappl (as they always have).
inline const can::PcapngWriteOptions kPcapngOptions{""};

/// Seconds of a time in ns, for reports. Divided, not multiplied by 1e-9, so that it is the
/// double nearest the exact value and 300 ms prints as 0.3, not 0.30000000000000004.
inline double to_s(TimeNs t) { return static_cast<double>(t) / 1e9; }

}  // namespace hil::bench::run
