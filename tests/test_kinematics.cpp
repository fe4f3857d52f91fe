// Forward kinematics, Jacobians and centre of mass, checked on every shipped and shared robot
// against independent implementations: KDL (parsed from the same URDF by kdl_parser), central
// finite differences, and a direct mass-weighted sum over the URDF links.

#include <catch2/catch.hpp>

#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>
#include <kdl/treefksolverpos_recursive.hpp>
#include <kdl/treejnttojacsolver.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include <map>
#include <random>

#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/kinematics/jacobian.hpp"
#include "retarget/model/urdf.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

struct KdlRobot {
  KDL::Tree tree;
  std::map<std::string, unsigned> qIndex;  // joint name → KDL q_nr
};

KdlRobot loadKdl(const std::string& path) {
  KdlRobot k;
  REQUIRE(kdl_parser::treeFromFile(path, k.tree));
  for (const auto& [name, element] : k.tree.getSegments()) {
    const KDL::Segment& seg = GetTreeElementSegment(element);
    if (seg.getJoint().getType() != KDL::Joint::None)
      k.qIndex[seg.getJoint().getName()] = GetTreeElementQNr(element);
  }
  return k;
}

/// KDL joint values from ours: mimic joints get multiplier · s + offset.
KDL::JntArray kdlJoints(const Model& model, const KdlRobot& kdl, const Eigen::VectorXd& s) {
  KDL::JntArray q(kdl.tree.getNrOfJoints());
  for (int b = 1; b < model.bodyCount(); ++b)
    q(kdl.qIndex.at(model.body(b).joint)) = jointPosition(model.body(b), s);
  return q;
}

Pose randomBase(std::mt19937_64& rng) {
  return {randomRotation(rng),
          Vector3(uniformIn(rng, -1, 1), uniformIn(rng, -1, 1), uniformIn(rng, 0, 1))};
}

/// Central finite differences of a frame's pose along each column of ν, with the base moved on
/// the left (p_B += δ e_k, R_B ← exp(δ e_k) R_B), matching the world-aligned convention.
Eigen::MatrixXd finiteDifferenceJacobian(const Model& model, Data& data, const Pose& base,
                                         const Eigen::VectorXd& s, int frame) {
  const double h = 1e-6;
  Eigen::MatrixXd J(6, model.nv());
  for (int c = 0; c < model.nv(); ++c) {
    Pose poses[2];
    for (int side = 0; side < 2; ++side) {
      const double d = side == 0 ? h : -h;
      Pose b = base;
      Eigen::VectorXd q = s;
      if (c < model.baseDofs()) {
        if (c < 3)
          b.p[c] += d;
        else
          b.R = exp(d * Vector3::Unit(c - 3)) * b.R;
      } else {
        q[c - model.baseDofs()] += d;
      }
      forwardKinematics(model, data, b, q);
      poses[side] = updateFramePlacement(model, data, frame);
    }
    J.col(c).head<3>() = (poses[0].p - poses[1].p) / (2 * h);
    J.col(c).tail<3>() = log(poses[0].R * poses[1].R.transpose()) / (2 * h);
  }
  return J;
}

}  // namespace

TEST_CASE("FK and Jacobians agree with KDL and finite differences on every robot", "[kinematics]") {
  if (!test::haveSharedData()) WARN("../shared/data is absent: checking the shipped models only");
  for (const auto& robot : test::allRobots()) {
    CAPTURE(robot.name);
    const Model model = loadUrdf(robot.path.string(), robot.base);
    const Model fixed = loadUrdf(robot.path.string(), Base::Fixed);
    const KdlRobot kdl = loadKdl(robot.path.string());
    KDL::TreeFkSolverPos_recursive kdlFk(kdl.tree);
    KDL::TreeJntToJacSolver kdlJac(kdl.tree);
    Data data(model), fixedData(fixed);
    std::mt19937_64 rng(2026);
    Eigen::MatrixXd J(6, model.nv()), Jfixed(6, fixed.nv()), Jang(3, model.nv());
    double fkError = 0, jacKdlError = 0, jacFdError = 0;

    for (int trial = 0; trial < 100; ++trial) {
      const Eigen::VectorXd s = test::randomJoints(model, rng);
      const Pose base = randomBase(rng);
      forwardKinematics(model, data, base, s);
      updateFramePlacements(model, data);
      forwardKinematics(fixed, fixedData, Pose::identity(), s);
      const KDL::JntArray q = kdlJoints(model, kdl, s);

      // Poses of every link: ours (with a floating base) = base · KDL's root-relative pose.
      for (int f = 0; f < model.frameCount(); ++f) {
        KDL::Frame kf;
        if (model.frame(f).name == model.body(0).name) continue;  // KDL's root has no segment
        REQUIRE(kdlFk.JntToCart(q, kf, model.frame(f).name) >= 0);
        Pose k;
        for (int r = 0; r < 3; ++r) {
          k.p[r] = kf.p(r);
          for (int c = 0; c < 3; ++c) k.R(r, c) = kf.M(r, c);
        }
        const Pose expected = base * k;
        const Pose& ours = data.oMf[f];
        fkError = std::max({fkError, (ours.p - expected.p).cwiseAbs().maxCoeff(),
                            (ours.R - expected.R).cwiseAbs().maxCoeff()});
      }

      // Jacobians: every 10th trial on every frame against KDL (fixed base, where KDL's root is
      // the world), and a few frames against finite differences (floating base, all columns).
      if (trial % 10 != 0) continue;
      for (int f = 0; f < fixed.frameCount(); ++f) {
        if (fixed.frame(f).name == fixed.body(0).name) continue;
        KDL::Jacobian kj(kdl.tree.getNrOfJoints());
        REQUIRE(kdlJac.JntToJac(q, kj, fixed.frame(f).name) >= 0);
        Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(6, fixed.nv());
        for (int b = 1; b < fixed.bodyCount(); ++b) {
          const Body& body = fixed.body(b);
          expected.col(fixed.column(body.variable)) +=
              body.multiplier * kj.data.col(kdl.qIndex.at(body.joint));
        }
        frameJacobian(fixed, fixedData, f, Jfixed);
        jacKdlError = std::max(jacKdlError, (Jfixed - expected).cwiseAbs().maxCoeff());
      }
      for (int f = 0; f < model.frameCount(); f += std::max(1, model.frameCount() / 7)) {
        forwardKinematics(model, data, base, s);
        frameJacobian(model, data, f, J);
        frameAngularJacobian(model, data, f, Jang);
        CHECK((Jang - J.bottomRows<3>()).cwiseAbs().maxCoeff() == 0.0);
        SparseJacobian sparse(model);
        frameJacobian(model, data, f, sparse);
        Eigen::MatrixXd expanded(6, model.nv());
        sparse.toDense(expanded);
        CHECK((expanded - J).cwiseAbs().maxCoeff() == 0.0);
        const Eigen::MatrixXd fd = finiteDifferenceJacobian(model, data, base, s, f);
        jacFdError = std::max(jacFdError, (J - fd).cwiseAbs().maxCoeff());
      }
    }
    INFO("max |FK − KDL| = " << fkError << ", |J − J_KDL| = " << jacKdlError
                             << ", |J − J_fd| = " << jacFdError);
    CHECK(fkError < 1e-10);
    CHECK(jacKdlError < 1e-10);
    CHECK(jacFdError < 1e-6);
  }
}

TEST_CASE("FK of rotations only: the same rotations and axes, positions untouched",
          "[kinematics]") {
  // Guards KinematicsScope::Rotations (the retargeter's step without position-reading
  // constraints): bit-identical rotations and axes to the full pass on every robot, and the
  // positions left as they were (no partial write).
  for (const auto& robot : test::allRobots()) {
    CAPTURE(robot.name);
    const Model model = loadUrdf(robot.path.string(), robot.base);
    Data full(model), rotations(model);
    std::mt19937_64 rng(7);
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::VectorXd s = test::randomJoints(model, rng);
      const Pose base = randomBase(rng);
      for (Pose& pose : rotations.oMb) pose.p = Vector3(1.5, -2.5, 3.5);
      forwardKinematics(model, full, base, s);
      forwardKinematics<KinematicsScope::Rotations>(model, rotations, base, s);
      for (int b = 0; b < model.bodyCount(); ++b) {
        CAPTURE(b);
        CHECK(rotations.oMb[b].R == full.oMb[b].R);
        CHECK(rotations.axis[b] == full.axis[b]);
        if (b > 0) CHECK(rotations.oMb[b].p == Vector3(1.5, -2.5, 3.5));
      }
    }
  }
}

TEST_CASE("CoM equals the mass-weighted sum over links, its Jacobian matches differences",
          "[kinematics][com]") {
  for (const auto& robot : test::allRobots()) {
    CAPTURE(robot.name);
    const Model model = loadUrdf(robot.path.string(), robot.base);
    Data data(model);
    std::mt19937_64 rng(11);
    Eigen::MatrixXd J(3, model.nv());
    double mass = 0;
    for (const Frame& f : model.frames()) mass += f.inertial.mass;
    CHECK(std::abs(mass - model.totalMass()) < 1e-12 * std::max(1.0, mass));
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::VectorXd s = test::randomJoints(model, rng);
      const Pose base = randomBase(rng);
      forwardKinematics(model, data, base, s);
      updateFramePlacements(model, data);
      // Direct: Σ_links m·(oMf · c_link) / M, independent of the body merge and subtree pass.
      Vector3 direct = Vector3::Zero();
      for (int f = 0; f < model.frameCount(); ++f)
        direct += model.frame(f).inertial.mass * data.oMf[f].act(model.frame(f).inertial.com);
      direct /= mass;
      const Vector3 com = centerOfMass(model, data);
      CHECK((com - direct).cwiseAbs().maxCoeff() < 1e-12);

      centerOfMassJacobian(model, data, J);
      const double h = 1e-6;
      Eigen::MatrixXd fd(3, model.nv());
      for (int c = 0; c < model.nv(); ++c) {
        Vector3 ends[2];
        for (int side = 0; side < 2; ++side) {
          const double d = side == 0 ? h : -h;
          Pose b = base;
          Eigen::VectorXd q = s;
          if (c < model.baseDofs()) {
            if (c < 3)
              b.p[c] += d;
            else
              b.R = exp(d * Vector3::Unit(c - 3)) * b.R;
          } else {
            q[c - model.baseDofs()] += d;
          }
          forwardKinematics(model, data, b, q);
          ends[side] = centerOfMass(model, data);
        }
        fd.col(c) = (ends[0] - ends[1]) / (2 * h);
      }
      CHECK((J - fd).cwiseAbs().maxCoeff() < 1e-6);
    }
  }
}

TEST_CASE("point Jacobian of a frame origin equals the frame Jacobian's linear rows",
          "[kinematics]") {
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  Data data(model);
  std::mt19937_64 rng(5);
  forwardKinematics(model, data, randomBase(rng), test::randomJoints(model, rng));
  Eigen::MatrixXd J(6, model.nv()), Jp(3, model.nv());
  const int f = model.frameIndex("l_sole");
  frameJacobian(model, data, f, J);
  const Pose& oMf = updateFramePlacement(model, data, f);
  pointJacobian(model, data, model.frame(f).body, oMf.p, Jp);
  CHECK((Jp - J.topRows<3>()).cwiseAbs().maxCoeff() == 0.0);
}
