// Must NOT compile: DampedLeastSquares ignores general rows, and LinearJointCoupling needs them.
// The test (tests/CMakeLists.txt) builds this file and expects the static_assert's sentence.
#include "retarget/constraints/linear_joint_coupling.hpp"
#include "retarget/qp/damped_least_squares.hpp"
#include "retarget/retargeting/retargeter.hpp"

using Impossible = retarget::Retargeter<retarget::LogMap, retarget::DampedLeastSquares,
                                        retarget::LinearJointCoupling>;
int main() {
  return sizeof(Impossible) > 0 ? 0 : 1;
}
