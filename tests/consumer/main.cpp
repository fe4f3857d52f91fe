#include <retarget/model/urdf.hpp>
#include <retarget/retarget.hpp>

#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const retarget::Model model = retarget::loadUrdf(argv[1], retarget::Base::Floating);
  retarget::Data data(model);
  retarget::forwardKinematics(model, data, retarget::Pose::identity(),
                              Eigen::VectorXd::Zero(model.variableCount()));
  std::cout << model.name() << ": " << model.nv()
            << " velocity variables, CoM z = " << retarget::centerOfMass(model, data).z() << "\n";
  return model.nv() > 6 ? 0 : 1;
}
