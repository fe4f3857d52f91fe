#pragma once
// One entry point for robot files: URDF (<robot>) or MJCF (<mujoco>), told apart by the root
// element rather than the file name (MuJoCo models end in .xml, as some URDFs do).

#include <tinyxml2.h>

#include <string>

#include "retarget/model/mjcf.hpp"
#include "retarget/model/urdf.hpp"

namespace retarget {

enum class RobotFormat { Urdf, Mjcf };

/// The format of a robot file, from its root element; an Error for anything else.
inline RobotFormat robotFormat(const std::string& path) {
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(path.c_str()) != tinyxml2::XML_SUCCESS) {
    if (doc.ErrorID() == tinyxml2::XML_ERROR_FILE_NOT_FOUND ||
        doc.ErrorID() == tinyxml2::XML_ERROR_FILE_COULD_NOT_BE_OPENED)
      throw Error(path + ": cannot open robot file");
    throw Error(path + ":" + std::to_string(doc.ErrorLineNum()) +
                ": not a robot file: malformed XML (" + doc.ErrorName() + ")");
  }
  const tinyxml2::XMLElement* root = doc.RootElement();
  const std::string name = root ? root->Name() : "";
  if (name == "robot") return RobotFormat::Urdf;
  if (name == "mujoco") return RobotFormat::Mjcf;
  throw Error(path + ": not a robot file: the root element is <" + name +
              ">, neither <robot> (URDF) nor <mujoco> (MJCF)");
}

/// Loads a URDF or MJCF file with the base the caller chooses.
inline Model loadRobot(const std::string& path, Base base) {
  return robotFormat(path) == RobotFormat::Mjcf ? loadMjcf(path, base) : loadUrdf(path, base);
}

}  // namespace retarget
