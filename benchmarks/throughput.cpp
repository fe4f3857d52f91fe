// throughput/<clip>/<robot>: a whole recording retargeted offline (the `retarget run` loop,
// without the CSV), from the parsed motion to the last frame. Needs ../shared/data.

#include <filesystem>

#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "support.hpp"

namespace retarget::bench {
namespace {

void throughput(benchmark::State& state, const std::filesystem::path& clip,
                const std::filesystem::path& urdf, const std::filesystem::path& config) {
  const MappingFile file = loadMapping(config.string());
  const Model model = loadUrdf(urdf.string(), file.floatingBase ? Base::Floating : Base::Fixed);
  const Motion motion = readBvh(clip.string());
  const LinkMap map = resolveMapping(file, model, motion);
  double checksum = 0;
  for (auto _ : state) {
    const RetargetingSummary s = retargetMotion<LogMap>(
        model, file, map, motion, 0.0,
        [&](const HumanFrame&, const Pose&, const Eigen::VectorXd& q) { checksum += q[0]; });
    benchmark::DoNotOptimize(checksum);
  }
  state.counters["frames"] = double(motion.frames.size());
}

const bool registered = [] {
  const std::filesystem::path shared = RETARGET_SHARED_DATA, src = RETARGET_SOURCE_DIR;
  if (!std::filesystem::is_directory(shared / "motions")) return false;
  benchmark::RegisterBenchmark("throughput/13_26/icub", [=](benchmark::State& st) {
    throughput(st, shared / "motions/bvh/13_26.bvh", shared / "robots/icub/iCubGazeboV2_5.urdf",
               src / "configs/icub.yaml");
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("throughput/13_26/human66", [=](benchmark::State& st) {
    throughput(st, shared / "motions/bvh/13_26.bvh",
               shared / "robots/human/humanSubject01_66dof.urdf", src / "configs/human66.yaml");
  })->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace retarget::bench
