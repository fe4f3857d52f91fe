#pragma once
// The live commands of `retarget` (docs/io.md, "Live: the MVN stream"):
//   retarget stream --listen [ADDR:]PORT --robot R --map M [--out joints.csv] [--report page]
//                   [--send HOST:PORT] [--rate HZ] [--calibrate-after S | --calibration FILE]
//   retarget replay FILE.{mvnx,bvh} --to HOST:PORT [--speed X] [--loop] [--save-sent F.mvnx]

#include <string>
#include <vector>

namespace retarget::tools {

int streamCommand(const std::vector<std::string>& args);
int replayCommand(const std::vector<std::string>& args);

}  // namespace retarget::tools
