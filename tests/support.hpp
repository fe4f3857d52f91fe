#pragma once
// Shared helpers for the tests: where the robots are, random configurations.

#include <array>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "retarget/io/mapping_file.hpp"
#include "retarget/lie/random.hpp"
#include "retarget/model/model.hpp"
#include "retarget/offline/contact_schedule.hpp"
#include "retarget/quality/ground_support.hpp"

namespace retarget::test {

inline std::filesystem::path sourceDir() {
  return RETARGET_SOURCE_DIR;
}
inline std::filesystem::path sharedData() {
  return RETARGET_SHARED_DATA;
}
inline bool haveSharedData() {
  return std::filesystem::is_directory(sharedData() / "robots");
}

struct RobotFile {
  std::string name;
  std::filesystem::path path;
  Base base;
};

/// The project's own models (always present).
inline std::vector<RobotFile> shippedRobots() {
  return {{"humanoid", sourceDir() / "models/retarget_humanoid.urdf", Base::Floating},
          {"human", sourceDir() / "models/retarget_human.urdf", Base::Floating}};
}

/// The third-party robots of ../shared/data (empty when the folder is absent).
inline std::vector<RobotFile> sharedRobots() {
  if (!haveSharedData()) return {};
  const auto r = sharedData() / "robots";
  return {{"icub", r / "icub/iCubGazeboV2_5.urdf", Base::Floating},
          {"nao", r / "nao/nao_V50.urdf", Base::Floating},
          {"atlas", r / "atlas/atlas_convex_hull.urdf", Base::Floating},
          {"baxter", r / "baxter/baxter.urdf", Base::Fixed},
          {"human66", r / "human/humanSubject01_66dof.urdf", Base::Floating},
          {"human48", r / "human/humanSubject01_48dof.urdf", Base::Floating}};
}

inline std::vector<RobotFile> allRobots() {
  auto robots = shippedRobots();
  for (auto& r : sharedRobots()) robots.push_back(r);
  return robots;
}

/// A configuration drawn uniformly within the joint limits (unbounded joints in [−π, π]).
inline Eigen::VectorXd randomJoints(const Model& model, std::mt19937_64& rng) {
  Eigen::VectorXd s(model.variableCount());
  for (int i = 0; i < model.variableCount(); ++i) {
    const JointLimits& l = model.variable(i).limits;
    const double lo = std::isfinite(l.lower) ? l.lower : -kPi;
    const double hi = std::isfinite(l.upper) ? l.upper : kPi;
    s[i] = uniformIn(rng, lo, hi);
  }
  return s;
}

/// Two 0.2 × 0.1 soles side by side in the ground plane, centres at y = ±0.1 (foot 0 on the
/// left), for ContactSchedule.
inline std::array<ContactSchedule::Corners, ContactSchedule::kMaxFeet> sideBySideSoles() {
  std::array<ContactSchedule::Corners, ContactSchedule::kMaxFeet> soles{};
  for (int f = 0; f < 2; ++f)
    for (int c = 0; c < 4; ++c)
      soles[std::size_t(f)][std::size_t(c)] =
          Eigen::Vector2d(c & 1 ? 0.1 : -0.1, (f == 0 ? 0.1 : -0.1) + (c & 2 ? 0.05 : -0.05));
  return soles;
}

/// The soles of a mapping file's `feet`, as quality/ measures them.
inline std::vector<SoleRectangle> solesOf(const Model& model, const MappingFile& file) {
  std::vector<SoleRectangle> soles;
  for (const MappingFile::Foot& f : file.feet)
    soles.push_back({model.frameIndex(f.frame), f.length, f.width, f.offset});
  return soles;
}

}  // namespace retarget::test
