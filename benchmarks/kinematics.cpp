// kinematics/<robot>: forward kinematics plus the Jacobians (sparse form: the non-zero columns
// only, as the retargeting step uses them) of the links a whole-body retargeting maps, over a
// seeded random walk of configurations (as a suit stream moves).

#include <random>

#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/kinematics/jacobian.hpp"
#include "retarget/lie/random.hpp"
#include "retarget/model/urdf.hpp"
#include "support.hpp"

namespace retarget::bench {
namespace {

void kinematicsBenchmark(benchmark::State& state, const Robot& robot) {
  const Model model = loadUrdf(robot.urdf.string(), robot.base);
  Data data(model);
  std::vector<int> frames;
  for (const auto& link : robot.mappedLinks) frames.push_back(model.frameIndex(link));
  std::vector<SparseJacobian> jacobians(frames.size(), SparseJacobian(model));
  const std::vector<Eigen::VectorXd> walk = randomWalk(model, 1024);
  const Pose base;
  std::size_t tick = 0;
  timePerCall(state, [&] {
    const Eigen::VectorXd& s = walk[tick++ % walk.size()];
    forwardKinematics(model, data, base, s);
    for (std::size_t k = 0; k < frames.size(); ++k)
      frameJacobian(model, data, frames[k], jacobians[k]);
    benchmark::DoNotOptimize(jacobians.back().values.data());
  });
  state.counters["links"] = double(frames.size());
  state.counters["nv"] = model.nv();
}

const bool registered = [] {
  for (const Robot& robot : robots())
    benchmark::RegisterBenchmark(("kinematics/" + robot.name).c_str(),
                                 [robot](benchmark::State& st) { kinematicsBenchmark(st, robot); })
        ->UseManualTime()
        ->Unit(benchmark::kMicrosecond);
  return true;
}();

}  // namespace
}  // namespace retarget::bench
