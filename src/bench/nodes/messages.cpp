#include "bench/nodes/messages.hpp"

#include <map>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::bench {

double Decoded::get(std::string_view signal) const {
  for (const auto& s : signals) {
    if (s.signal->name == signal) return s.value.physical;
  }
  throw std::out_of_range(fmt::format("message {} has no signal {}",
                                      message ? message->name : "?", signal));
}

Catalogue::Catalogue(const std::string& dbc_path) : db_(can::load_dbc(dbc_path)) {}
Catalogue::Catalogue(can::Database db) : db_(std::move(db)) {}

const can::Message& Catalogue::message(std::string_view name) const {
  const can::Message* m = db_.find(name);
  if (m == nullptr) throw std::out_of_range(fmt::format("catalogue has no message {}", name));
  return *m;
}

can::Frame Catalogue::encode(const can::Message& message, Values values) const {
  std::map<std::string, double, std::less<>> physical;
  for (const auto& [k, v] : values) physical.emplace(std::string(k), v);
  can::EncodeOptions options;
  options.out_of_range = can::OutOfRange::clamp;
  return can::encode_message(message, physical, options);
}

bool Catalogue::decode(const can::Frame& frame, Decoded& out) const {
  out.message = frame.is_data() ? db_.find(frame) : nullptr;
  if (out.message == nullptr) {
    out.signals.clear();
    return false;
  }
  can::decode_message(*out.message, frame.payload(), out.signals);
  return true;
}

int Catalogue::node_number(std::string_view transmitter) const {
  for (std::size_t i = 0; i < db_.nodes.size() && i < static_cast<std::size_t>(kNodeCount); ++i) {
    if (db_.nodes[i].name == transmitter) return static_cast<int>(i + 1);
  }
  return 0;
}

std::string Catalogue::value_name(std::string_view message, std::string_view signal, std::int64_t raw) const {
  const can::Signal* s = this->message(message).find_signal(signal);
  if (s == nullptr) return "?";
  const auto it = s->value_descriptions.find(raw);
  return it == s->value_descriptions.end() ? "?" : it->second;
}

std::int64_t Catalogue::value_of(std::string_view message, std::string_view signal, std::string_view name) const {
  const can::Signal* s = this->message(message).find_signal(signal);
  if (s != nullptr) {
    for (const auto& [raw, text] : s->value_descriptions) {
      if (text == name) return raw;
    }
  }
  throw std::out_of_range(fmt::format("catalogue: {}.{} has no value named {}", message, signal, name));
}

std::string agv_names::wheel_command(int wheel) { return fmt::format("WHEEL{}_CMD", wheel); }
std::string agv_names::heartbeat(int node) { return fmt::format("HEARTBEAT_N{}", node); }

std::vector<std::string> agv_names::required_messages() {
  std::vector<std::string> names;
  for (const std::string_view n : {kTask, kImuMotion, kWheelModeCmd}) names.emplace_back(n);
  for (const char* n : {"IMU_VELOCITY", "LASER_OBSTACLES", "ULTRASONIC_RANGE", "RFWIRE_GUIDE", "BATTERY_STATUS", "MAP_POSE"})
    names.emplace_back(n);
  for (int w = 1; w <= 4; ++w) {
    names.push_back(wheel_command(w));
    names.push_back(fmt::format("WHEEL{}_STATUS", w));
  }
  for (int n = 1; n <= kNodeCount; ++n) names.push_back(heartbeat(n));
  return names;
}

std::string default_dbc_path() {
#ifdef AGV_DEFAULT_SOURCE_DIR
  return AGV_DEFAULT_SOURCE_DIR "/fixtures/agv.dbc";
#else
  return "fixtures/agv.dbc";
#endif
}

}  // namespace hil::bench
