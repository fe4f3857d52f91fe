// The README's demo: loads the shipped humanoid (or a URDF given on the command line), prints
// what the model holds and its kinematics in a few postures.
//   retarget_demo [robot.urdf [fixed|floating]]

#include <retarget/model/urdf.hpp>
#include <retarget/retarget.hpp>

#include <cstdio>
#include <iostream>
#include <string>

using namespace retarget;

namespace {

void printSummary(const Model& model) {
  std::printf("robot '%s' (%s)\n", model.name().c_str(), model.source().c_str());
  std::printf("  %d links (frames), %d rigid bodies, %d independent joints, nv = %d (%s base)\n",
              model.frameCount(), model.bodyCount(), model.variableCount(), model.nv(),
              model.floatingBase() ? "floating" : "fixed");
  std::printf("  total mass %.3f kg\n", model.totalMass());
  std::printf("  %-24s %-10s %10s %10s %10s\n", "joint", "type", "lower", "upper", "velocity");
  for (const Variable& v : model.variables())
    std::printf("  %-24s %-10s %10.4f %10.4f %10.4f\n", v.name.c_str(), toString(v.type),
                v.limits.lower, v.limits.upper, v.limits.velocity);
}

void printPosture(const Model& model, const char* label, const Eigen::VectorXd& s) {
  Data data(model);
  forwardKinematics(model, data, Pose::identity(), s);
  const Vector3 com = centerOfMass(model, data);
  std::printf("\n%s: CoM (%.4f, %.4f, %.4f) m relative to the base\n", label, com.x(), com.y(),
              com.z());
  Eigen::MatrixXd J(6, model.nv());
  // The first few leaf frames: where the extremities are and how many joints move each.
  int shown = 0;
  for (int f = 0; f < model.frameCount() && shown < 8; ++f) {
    const Frame& frame = model.frame(f);
    bool leaf = true;
    for (const Body& b : model.bodies()) leaf &= b.parent != frame.body;
    if (!leaf || frame.body_M_frame.p.isZero()) continue;
    const Pose& oMf = updateFramePlacement(model, data, f);
    frameJacobian(model, data, f, J);
    int moving = 0;
    for (int c = model.baseDofs(); c < model.nv(); ++c) moving += !J.col(c).isZero();
    const Vector3 rv = log(oMf.R);
    std::printf(
        "  %-16s at (%7.4f, %7.4f, %7.4f), rotation vector (%6.3f, %6.3f, %6.3f), %d joints move "
        "it\n",
        frame.name.c_str(), oMf.p.x(), oMf.p.y(), oMf.p.z(), rv.x(), rv.y(), rv.z(), moving);
    ++shown;
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string path = argc > 1 ? argv[1] : RETARGET_MODELS_DIR "/retarget_humanoid.urdf";
    const Base base = argc > 2 && std::string(argv[2]) == "fixed" ? Base::Fixed : Base::Floating;
    const Model model = loadUrdf(path, base);
    printSummary(model);
    printPosture(model, "zero posture", Eigen::VectorXd::Zero(model.variableCount()));
    Eigen::VectorXd mid(model.variableCount());
    for (int i = 0; i < model.variableCount(); ++i) {
      const JointLimits& l = model.variable(i).limits;
      mid[i] = std::isfinite(l.lower) && std::isfinite(l.upper) ? 0.5 * (l.lower + l.upper) : 0.0;
    }
    printPosture(model, "mid-range posture", mid);
  } catch (const Error& e) {
    std::cerr << "retarget_demo: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
