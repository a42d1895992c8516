// Real-time factor of the full plant: 1 ms steps (Bullet at 250 Hz, forces at 1 kHz), LMS291 at 75 Hz with 181 beams
// (180 deg at 1 deg), its latest scan read as each telegram is due (a 372-byte telegram
// every 96.875 ms at 38400 Bd, --laser-baud), IMU, ultrasonic and RF wire sampled as the nodes would, in the
// warehouse world, on one core. Prints "plant: VALUE x realtime": simulated seconds per
// wall-clock second, the median of the repeats (min and max beside it), after
// the per-CPU-second figure of this thread. Then the same drive on the world's first rough
// area (start moved to its centre), its figure printed on its own line before the last:
// "rough floor: VALUE x realtime", with the share of wheel contacts that were on it.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <random>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "common/bench_stats.hpp"

#include "plant/plant.hpp"

using namespace hil::plant;

namespace {


struct Factors {
  double wall = 0.0;  // simulated s per wall-clock s
  double cpu = 0.0;   // simulated s per CPU s of this thread
  double on_rough = 0.0;  // share of wheel contacts on a rough area
};

Factors run_once(const WorldDescription& world, double seconds, std::uint64_t seed, double laser_baud,
                 double* checksum) {
  std::mt19937_64 rng(seed);
  PlantConfig config;  // laser: 180 deg, 1 deg, 75 Hz mirror
  Plant plant(world, config, rng);
  const MecanumKinematics k(config.vehicle.kinematics);
  const double dt = 1e-3;
  const long steps = static_cast<long>(seconds / dt);
  const double k_e = config.motor.torque_constant_nm_a * config.motor.gear_ratio;
  // The laser node's telegrams: 0xB0 with 181 values, 2 N + 10 bytes of 10 bits (8N1).
  const double telegram_s = (2.0 * plant.laser().beam_count() + 10.0) * 10.0 / laser_baud;
  double next_telegram_s = telegram_s;
  double sum = 0.0;
  long rough_contacts = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = hil::bench::thread_cpu_s();
  for (long s = 0; s < steps; ++s) {
    // A slow figure of strafes and turns; proportional speed loop like the wheel nodes.
    const double t = static_cast<double>(s) * dt;
    const Twist twist(0.3 * std::cos(0.2 * t), 0.3 * std::sin(0.2 * t), 0.2 * std::sin(0.05 * t));
    const WheelVector w = k.inverse(twist);
    for (int n = 0; n < kWheelCount; ++n)
      plant.set_motor_voltage(n, k_e * w[n] + 3.0 * (w[n] - plant.wheel_rate_rad_s(n)));
    plant.step(dt);
    if (s % 10 == 0) sum += plant.imu_sample().specific_force_m_s2.x();          // IMU 100 Hz
    if (s % 50 == 0) sum += plant.ultrasonic_range().range_m;                    // sonar 20 Hz
    if (s % 10 == 5) sum += plant.rf_wire().signal_v;                            // RF 100 Hz
    if (s % 20 == 0) sum += static_cast<double>(plant.encoder_counts(static_cast<int>(s / 20 % 4)));  // encoders
    if (t + dt >= next_telegram_s) {  // a telegram is due: the latest complete scan
      const LaserScan& scan = plant.laser_scan();
      for (std::uint16_t v : scan.values) sum += 1e-3 * v;
      next_telegram_s += telegram_s;
    }
    for (const auto& wheel : plant.world().wheels()) rough_contacts += wheel.on_rough ? 1 : 0;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = hil::bench::thread_cpu_s() - c0;
  *checksum = sum + static_cast<double>(plant.laser_scan().scan_count);
  return Factors{seconds / wall, cpu > 0 ? seconds / cpu : 0.0,
                 static_cast<double>(rough_contacts) / static_cast<double>(steps * kWheelCount)};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Measures the plant's real-time factor (simulated seconds per wall-clock second)."};
  std::string world_path = std::string(AGV_FIXTURES_DIR) + "/worlds/warehouse.yaml";
  double seconds = 20.0;
  int repeats = 5;
  std::uint64_t seed = 1;
  double laser_baud = 38400;
  app.add_option("--world", world_path, "world file")->check(CLI::ExistingFile);
  app.add_option("--seconds", seconds, "simulated seconds per repeat")->check(CLI::PositiveNumber);
  app.add_option("--repeats", repeats, "repeats (median, min and max reported)")->check(CLI::Range(hil::bench::kMinRuns, 100));
  app.add_option("--seed", seed, "seed of the run's generator");
  app.add_option("--laser-baud", laser_baud, "the laser's serial link: a scan is read as each telegram is due")
      ->check(CLI::Range(9600.0, 500000.0));
  CLI11_PARSE(app, argc, argv);
  try {
    const WorldDescription world = load_world(world_path);
    // Repeats of one drive; returns the median wall-clock factor (min and max beside it).
    auto measure = [&](const WorldDescription& w, const char* label) {
      std::vector<double> wall;
      std::vector<double> cpu;
      double on_rough = 0.0;
      for (int r = 0; r < repeats; ++r) {
        double checksum = 0.0;
        const Factors f = run_once(w, seconds, seed, laser_baud, &checksum);
        wall.push_back(f.wall);
        cpu.push_back(f.cpu);
        on_rough = f.on_rough;
        std::printf("%srepeat %d: %.1f x realtime wall-clock, %.1f x per CPU second (%.0f simulated s, checksum %.9g)\n",
                    label, r + 1, f.wall, f.cpu, seconds, checksum);
      }
      const hil::bench::Stats ws = hil::bench::stats_of(wall);
      std::printf("%sx realtime per CPU second of this thread: %s\n", label,
                  hil::bench::describe(hil::bench::stats_of(cpu), "%.1f").c_str());
      std::printf("%sx realtime wall-clock: %s; wheel contacts on rough floor %.0f %%\n", label,
                  hil::bench::describe(ws, "%.1f").c_str(), 100 * on_rough);
      return ws.median;
    };
    const double smooth = measure(world, "");
    if (!world.rough.empty()) {
      // The same drive from the centre of the first rough area.
      WorldDescription rough = world;
      const Eigen::Vector2d c = (rough.rough.front().min_m + rough.rough.front().max_m) / 2;
      rough.start = Pose2{c.x(), c.y(), 0.0};
      const double f = measure(rough, "rough floor ");
      std::printf("rough floor (%s): %.1f x realtime\n", rough.rough.front().name.c_str(), f);
    }
    std::printf("plant: %.1f x realtime\n", smooth);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "plant_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
