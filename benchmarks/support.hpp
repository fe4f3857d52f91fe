#pragma once
// Robots and the links a whole-body retargeting maps on each (the links of their mapping files in
// configs/), plus per-call timing that reports median, p99 and max, not only the mean.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "../tests/support.hpp"
#include "retarget/lie/random.hpp"
#include "retarget/model/model.hpp"
#include "retarget/retargeting/human_frame.hpp"

namespace retarget::bench {

struct Robot {
  std::string name;
  std::filesystem::path urdf;
  Base base;
  std::vector<std::string> mappedLinks;
};

/// The links a whole-body map uses on each robot (the links of its mapping file in configs/).
inline std::vector<std::string> mappedLinksOf(const std::string& robot) {
  if (robot == "humanoid" || robot == "icub")
    return {"root_link",   "chest",       "head",        "l_upper_arm", "r_upper_arm",
            "l_forearm",   "r_forearm",   "l_hand",      "r_hand",      "l_upper_leg",
            "r_upper_leg", "l_lower_leg", "r_lower_leg", "l_foot",      "r_foot"};
  if (robot == "nao")
    return {"torso",   "Head",   "LBicep", "RBicep", "LForeArm", "RForeArm", "l_wrist",
            "r_wrist", "LThigh", "RThigh", "LTibia", "RTibia",   "l_ankle",  "r_ankle"};
  if (robot == "atlas")
    return {"pelvis", "utorso", "head",   "l_clav", "r_clav", "l_uarm",
            "r_uarm", "l_larm", "r_larm", "l_hand", "r_hand", "l_uleg",
            "r_uleg", "l_lleg", "r_lleg", "l_foot", "r_foot"};
  if (robot == "baxter")
    return {"head",
            "left_upper_shoulder",
            "right_upper_shoulder",
            "left_upper_elbow",
            "right_upper_elbow",
            "left_lower_forearm",
            "right_lower_forearm",
            "left_hand",
            "right_hand"};
  return mvnSegmentNames();  // the human models: a link per Xsens segment
}

/// The tests' robots (tests/support.hpp: shipped always, shared ones when the data is present)
/// but the 48-DoF human, each with its mapped links.
inline std::vector<Robot> robots() {
  std::vector<Robot> out;
  for (const test::RobotFile& r : test::allRobots())
    if (r.name != "human48") out.push_back({r.name, r.path, r.base, mappedLinksOf(r.name)});
  return out;
}

/// A seeded random walk of joint configurations within the limits (unbounded joints kept in
/// ±3 rad), precomputed so that drawing it costs nothing inside the timed region.
inline std::vector<Eigen::VectorXd> randomWalk(const Model& model, std::size_t length,
                                               double step = 0.02, std::uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::VectorXd> walk;
  Eigen::VectorXd s = Eigen::VectorXd::Zero(model.variableCount());
  for (std::size_t t = 0; t < length; ++t) {
    for (int i = 0; i < s.size(); ++i) {
      const JointLimits& l = model.variable(i).limits;
      s[i] = std::clamp(s[i] + uniformIn(rng, -step, step), std::max(-3.0, l.lower),
                        std::min(3.0, l.upper));
    }
    walk.push_back(s);
  }
  return walk;
}

/// Times each call of `body` and reports median, p99 and max (ns) and the median's share of the
/// 5 ms budget of a 200 Hz loop. `prepare` runs before each call, outside the timed region.
template <class Prepare, class Body>
void timePerCall(benchmark::State& state, Prepare&& prepare, Body&& body) {
  std::vector<double> samples;
  samples.reserve(1 << 20);
  for (auto _ : state) {
    prepare();
    const auto start = std::chrono::steady_clock::now();
    body();
    const auto stop = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(stop - start).count();
    state.SetIterationTime(seconds);
    if (samples.size() < samples.capacity()) samples.push_back(seconds * 1e9);
  }
  if (samples.empty()) return;
  std::sort(samples.begin(), samples.end());
  const auto at = [&](double q) {
    return samples[static_cast<std::size_t>(q * double(samples.size() - 1))];
  };
  state.counters["p50_ns"] = at(0.5);
  state.counters["p99_ns"] = at(0.99);
  state.counters["max_ns"] = samples.back();
  state.counters["budget_5ms"] = at(0.5) / 5e6;
}
template <class Body>
void timePerCall(benchmark::State& state, Body&& body) {
  timePerCall(
      state, [] {}, body);
}

}  // namespace retarget::bench
