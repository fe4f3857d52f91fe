// libFuzzer target: the MJCF reader (tinyxml2 parse, default classes, the tree walk, geom
// inertia, equalities), then our model building, forward kinematics, Jacobians and the CoM at
// the zero posture. Every bad input must end in retarget::Error; any other exception, crash,
// hang, leak or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/kinematics/jacobian.hpp"
#include "retarget/model/mjcf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(bytes), size);
  try {
    const retarget::MjcfDescription d = retarget::mjcfDescriptionFromString(xml, "<fuzz mjcf>");
    const retarget::Model model = retarget::buildModel(d.description, d.base);
    retarget::Data data(model);
    const Eigen::VectorXd s = Eigen::VectorXd::Zero(model.variableCount());
    retarget::forwardKinematics(model, data, retarget::Pose{}, s);
    Eigen::MatrixXd J(6, model.nv());
    for (int f = 0; f < model.frameCount(); ++f) retarget::frameJacobian(model, data, f, J);
    retarget::centerOfMass(model, data);
  } catch (const retarget::Error&) {
    // The documented outcome for bad input.
  }
  return 0;
}
