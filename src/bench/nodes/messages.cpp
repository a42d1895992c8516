#include "bench/nodes/messages.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::bench {

namespace {
// The signal that selects the multiplexed groups (as can::decode_message takes it).
const can::Signal* top_multiplexor(const can::Message& m) {
  for (const auto& s : m.signals)
    if (s.is_multiplexor && !s.multiplexer_value) return &s;
  return nullptr;
}
}  // namespace

double Decoded::get(std::string_view signal) const {
  if (message != nullptr) {
    const std::vector<can::Signal>& all = message->signals;
    const std::size_t n = all.size();
    const std::size_t from = unique_names_ && next_ < n ? next_ : 0;
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = from + k < n ? from + k : from + k - n;
      const can::Signal& s = all[i];
      if (s.name != signal) continue;
      next_ = i + 1;
      // Catalogue::decode checked that every signal the frame selects lies within its
      // payload (the multiplexor too), so the bits come from the payload's word unchecked.
      if (s.multiplexer_value) {  // present only when the multiplexor selects its group
        const can::Signal* mux = top_multiplexor(*message);
        if (mux == nullptr || can::bits_of_word(*mux, word_) != *s.multiplexer_value) continue;
      }
      return can::bits_to_physical(s, can::bits_of_word(s, word_));
    }
  }
  throw std::out_of_range(fmt::format("message {} has no signal {}",
                                      message ? message->name : "?", signal));
}

double Decoded::get(const can::Signal& s) const {
  if (s.multiplexer_value) {  // as get(name): another group's signal is not in the frame
    const can::Signal* mux = top_multiplexor(*message);
    if (mux == nullptr || can::bits_of_word(*mux, word_) != *s.multiplexer_value) return get(std::string_view(s.name));
  }
  return can::bits_to_physical(s, can::bits_of_word(s, word_));
}

std::vector<can::DecodedSignal> Decoded::signals() const {
  if (message == nullptr) return {};
  return can::decode_message(*message, payload());
}

Catalogue::Catalogue(const std::string& dbc_path) : db_(can::load_dbc(dbc_path)) { index_messages(); }
Catalogue::Catalogue(can::Database db) : db_(std::move(db)) { index_messages(); }

void Catalogue::index_messages() {
  decodable_.clear();
  unique_names_.clear();
  for (const auto& m : db_.messages) {
    bool fits = m.dlc <= 8;
    for (const auto& s : m.signals) fits = fits && s.bytes_needed() <= m.dlc;
    decodable_.push_back(fits);
    std::vector<std::string_view> names;
    for (const auto& s : m.signals) names.push_back(s.name);
    std::sort(names.begin(), names.end());
    unique_names_.push_back(std::adjacent_find(names.begin(), names.end()) == names.end());
  }
}

const can::Message& Catalogue::message(std::string_view name) const {
  const can::Message* m = db_.find(name);
  if (m == nullptr) throw std::out_of_range(fmt::format("catalogue has no message {}", name));
  return *m;
}

namespace {
can::EncodeOptions catalogue_options() {
  can::EncodeOptions options;
  options.out_of_range = can::OutOfRange::clamp;
  return options;
}

// The values of a call, by position, without an allocation for any message of up to 64 signals.
template <typename F>
can::Frame with_values(Catalogue::Values values, F&& encode) {
  std::array<double, 64> small;  // the first values.size() are written before they are read
  std::vector<double> large;
  std::span<double> out(small.data(), values.size());
  if (values.size() > small.size()) {
    large.resize(values.size());
    out = large;
  }
  std::size_t i = 0;
  for (const auto& [name, v] : values) out[i++] = v;
  return encode(std::span<const double>(out));
}
}  // namespace

can::MessageEncoder Catalogue::encoder(const can::Message& message, std::span<const std::string_view> signals) const {
  return can::MessageEncoder(message, signals, catalogue_options());
}

can::Frame Catalogue::encode(const can::Message& message, Values values) const {
  std::vector<std::string_view> names;
  names.reserve(values.size());
  for (const auto& [k, v] : values) names.push_back(k);
  const can::MessageEncoder enc = encoder(message, names);
  return with_values(values, [&](std::span<const double> v) { return enc.encode(v); });
}

can::Frame Catalogue::encode(EncoderCache& cache, std::string_view name, Values values) const {
  bool same = cache.encoder_.message() != nullptr && cache.encoder_.message()->name == name &&
              cache.names_.size() == values.size();
  for (std::size_t i = 0; same && i < values.size(); ++i) same = cache.names_[i] == values.begin()[i].first;
  if (!same) {
    std::vector<std::string_view> names;
    for (const auto& [k, v] : values) names.push_back(k);
    cache.encoder_ = encoder(message(name), names);
    cache.names_.assign(names.begin(), names.end());
  }
  return with_values(values, [&](std::span<const double> v) { return cache.encoder_.encode(v); });
}

bool Catalogue::decode(const can::Frame& frame, Decoded& out) const {
  out.message = frame.is_data() ? db_.find(frame) : nullptr;
  if (out.message == nullptr) return false;
  const std::span<const std::uint8_t> payload = frame.payload();
  const auto index = static_cast<std::size_t>(out.message - db_.messages.data());
  if (!decodable_[index] || payload.size() < out.message->dlc) {
    // Decoded whole, as can::decode_message does: it throws for a payload that cannot
    // hold a signal the frame selects.
    (void)can::decode_message(*out.message, payload);
  }
  out.unique_names_ = unique_names_[index];
  out.next_ = 0;
  out.size_ = static_cast<std::uint8_t>(std::min<std::size_t>(payload.size(), out.payload_.size()));
  // The first 8 bytes in one copy of a fixed size (a Frame holds at least 8), and the
  // word of the first size_ of them, as can::payload_word reads out.payload().
  static_assert(sizeof(frame.data) >= sizeof(out.payload_));
  std::memcpy(out.payload_.data(), frame.data.data(), out.payload_.size());
  std::uint64_t word = 0;
  std::memcpy(&word, out.payload_.data(), sizeof word);
  if constexpr (std::endian::native == std::endian::big) word = __builtin_bswap64(word);
  out.word_ = out.size_ >= 8 ? word : word & ((std::uint64_t{1} << (8 * out.size_)) - 1);
  return true;
}

const can::Signal* Catalogue::resolve(const can::Message& message, std::string_view name) const {
  return unique_names_[index_of(message)] ? message.find_signal(name) : nullptr;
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
