#pragma once
// Shared helpers for the tests: where the robots are, random configurations.

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "retarget/lie/random.hpp"
#include "retarget/model/model.hpp"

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

}  // namespace retarget::test
