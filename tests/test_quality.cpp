// The written output and the figures measured from it. What each test guards:
//  - the joint CSV round trip: every number reads back as the same double, joints past a limit
//    are written on it, and a malformed file is refused naming its line and column;
//  - the CMU clips as written: a check of the file with zero slack on the joint limits holds
//    (the 9-digit format this replaced wrote joints on a limit up to 4.6e-9 rad past it);
//  - the quality's support test against an independent one (the half-planes of the supporting
//    lines of every pair of points) on an integer grid, where both are exact;
//  - the quality figures on postures whose answer is known by construction (flat, sliding,
//    lifted, on an edge, tilted, crossed legs);
//  - the figures measured from the written file equal those measured from memory, and on 02_01
//    onto iCub with balance they show the robot standing on its soles: the CoM over the soles
//    that are down on every frame, no skating, no tilted stance, no penetration.

#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>
#include <cstdio>
#include <optional>
#include <sstream>
#include <utility>

#include "retarget/generators/human_motion.hpp"
#include "retarget/io/bvh.hpp"
#include "retarget/io/joint_csv.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/quality/motion_quality.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

Model humanoid() {
  return loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
}

/// Writes (base, joints) rows and reads them back.
JointTrajectory roundTrip(const Model& model, const std::vector<Pose>& bases,
                          const std::vector<Eigen::VectorXd>& joints) {
  std::ostringstream out;
  JointCsvWriter writer(out, model);
  for (std::size_t k = 0; k < joints.size(); ++k)
    writer.write(0.01 * double(k), bases[k], joints[k]);
  return parseJointCsv(out.str(), "roundtrip.csv");
}

/// A uniform number in [−1, 1] on a grid of 1e-6, from RapidCheck.
double u01() {
  return double(*rc::gen::inRange(-1000000, 1000001)) / 1e6;
}

std::string errorOf(const std::string& text) {
  try {
    parseJointCsv(text, "bad.csv");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("Joint CSV: every number reads back as written, joints within their limits", "[io]") {
  const Model model = humanoid();
  rc::prop("random postures, some past the limits", [&] {
    const int rows = *rc::gen::inRange(1, 5);
    std::vector<Pose> bases;
    std::vector<Eigen::VectorXd> joints;
    for (int k = 0; k < rows; ++k) {
      Eigen::VectorXd s(model.variableCount());
      for (int v = 0; v < s.size(); ++v) {
        const JointLimits& l = model.variable(v).limits;
        // Anywhere in 1.4 × the range, or exactly on a limit, or a hair (1 ulp) past it.
        const int kind = *rc::gen::inRange(0, 4);
        const double u = u01();
        s[v] = kind == 0   ? 0.5 * (l.lower + l.upper) + 0.7 * u * (l.upper - l.lower)
               : kind == 1 ? l.upper
               : kind == 2 ? std::nextafter(l.upper, 10.0)
                           : std::nextafter(l.lower, -10.0);
      }
      joints.push_back(s);
      const Vector3 w(double(*rc::gen::inRange(-3000, 3001)) / 1000,
                      double(*rc::gen::inRange(-3000, 3001)) / 1000,
                      double(*rc::gen::inRange(-3000, 3001)) / 1000);
      bases.push_back({exp(w), Vector3(u01(), u01(), u01())});
    }
    const JointTrajectory t = roundTrip(model, bases, joints);
    RC_ASSERT(t.frameCount() == rows);
    RC_ASSERT(t.floatingBase);
    const std::vector<Eigen::VectorXd> read = jointsInModelOrder(t, model, "roundtrip.csv");
    for (int k = 0; k < rows; ++k) {
      RC_ASSERT(t.time[k] == 0.01 * double(k));
      RC_ASSERT(t.base[k].p == bases[k].p);  // bit for bit
      // The base through a quaternion and back: a few ulps (measured up to 1.1e-15).
      RC_ASSERT((t.base[k].R - bases[k].R).cwiseAbs().maxCoeff() < 4e-15);
      for (int v = 0; v < model.variableCount(); ++v) {
        const JointLimits& l = model.variable(v).limits;
        RC_ASSERT(read[k][v] == std::clamp(joints[k][v], l.lower, l.upper));
      }
    }
  });
}

TEST_CASE("Joint CSV: a malformed file is refused naming its line and column", "[io]") {
  const std::string header = "time,base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz,a,b\n";
  CHECK(errorOf("") == "bad.csv: empty joint CSV (no header)");
  CHECK(errorOf("t,a\n0,1\n").find("bad.csv:1:1: the header's first column is not 'time'") == 0);
  CHECK(errorOf(header + "0,0,0,0,1,0,0,0,1\n") == "bad.csv:2:18: 9 values, the header has 10");
  CHECK(errorOf(header + "0,0,0,0,1,0,0,0,1,2,3\n") ==
        "bad.csv:2:20: more values than the header's columns");
  CHECK(errorOf(header + "0,0,0,0,1,0,0,0,x,2\n") == "bad.csv:2:17: 'a' is not a finite number");
  CHECK(errorOf(header + "0,0,0,0,1,0,0,0,nan,2\n") == "bad.csv:2:17: 'a' is not a finite number");
  CHECK(errorOf(header + "0,0,0,0,2,0,0,0,1,2\n") ==
        "bad.csv:2:1: the base quaternion is not of unit norm");
  CHECK(errorOf("time,base_x,base_y,base_z,base_qw,base_qx,base_qz,base_qy\n")
            .find("header column 7 is 'base_qz', expected 'base_qy'") != std::string::npos);
  // Fixed base, CRLF line ends, no final newline: read.
  const JointTrajectory t = parseJointCsv("time,a,b\r\n0,1,2\r\n0.5,3,-4e-3", "ok.csv");
  REQUIRE(t.frameCount() == 2);
  CHECK_FALSE(t.floatingBase);
  CHECK(t.joints == std::vector<std::string>{"a", "b"});
  CHECK(t.positions[1][1] == -4e-3);
}

// The files `retarget run` writes on the clips where the old format went past the limits.
TEST_CASE("Joint CSV: the CMU clips as written pass a limit check with zero slack", "[io][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the zero-slack check of written clips");
    return;
  }
  const Model model =
      loadUrdf((test::sharedData() / "robots/icub/iCubGazeboV2_5.urdf").string(), Base::Floating);
  const MappingFile file = loadMapping((test::sourceDir() / "configs/icub.yaml").string());
  for (const char* clip : {"13_26", "16_36_daz"}) {
    const Motion motion =
        readBvh((test::sharedData() / "motions/bvh" / (std::string(clip) + ".bvh")).string());
    const LinkMap map = resolveMapping(file, model, motion);
    std::ostringstream csv;
    JointCsvWriter writer(csv, model);
    retargetMotion<LogMap>(model, file, map, motion, 0.0,
                           [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& s) {
                             writer.write(f.time, base, s);
                           });
    const JointTrajectory t = parseJointCsv(csv.str(), clip);
    long onLimit = 0, pastInOldFormat = 0, past = 0;
    for (const Eigen::VectorXd& s : jointsInModelOrder(t, model, clip))
      for (int v = 0; v < model.variableCount(); ++v) {
        const JointLimits& l = model.variable(v).limits;
        past += s[v] < l.lower || s[v] > l.upper;  // no slack at all
        onLimit += s[v] == l.lower || s[v] == l.upper;
        char old[32];
        std::snprintf(old, sizeof old, "%.9g", s[v]);
        const double o = std::strtod(old, nullptr);
        pastInOldFormat += o < l.lower || o > l.upper;
      }
    std::printf(
        "%s onto iCub: %ld joint-frames on a limit, %ld past it as written, %ld past it "
        "in 9 digits\n",
        clip, onLimit, past, pastInOldFormat);
    INFO(clip);
    CHECK(past == 0);
    CHECK(onLimit > 100);          // the check bites: many joints sit on their limits
    CHECK(pastInOldFormat > 100);  // and the old format put them past
  }
}

// The independent support test: p is in the hull of the points when, for every pair whose line
// has every point on one side (a supporting line), p is on that side too; and with no area
// spanned, never. Exact on integers, like the quality's triangle test.
TEST_CASE("Quality: the support test against the supporting half-planes", "[quality]") {
  rc::prop("random point sets and queries on an integer grid", [] {
    const int n = *rc::gen::inRange(1, 13);
    const auto coordinate = rc::gen::inRange(-12, 13);
    std::vector<Eigen::Vector2d> points(static_cast<std::size_t>(n));
    for (Eigen::Vector2d& p : points) p = Eigen::Vector2d(*coordinate, *coordinate);
    const auto side = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                         const Eigen::Vector2d& q) {
      const double c = (b.x() - a.x()) * (q.y() - a.y()) - (b.y() - a.y()) * (q.x() - a.x());
      return (c > 0) - (c < 0);
    };
    bool area = false;
    for (const auto& a : points)
      for (const auto& b : points)
        for (const auto& c : points) area = area || side(a, b, c) != 0;
    RC_ASSERT(spansArea(points) == area);
    const auto inside = [&](const Eigen::Vector2d& q) {
      if (!area) return false;
      for (const auto& a : points)
        for (const auto& b : points) {
          if (a == b) continue;
          int lo = 1, hi = -1;
          for (const auto& c : points) {
            lo = std::min(lo, side(a, b, c));
            hi = std::max(hi, side(a, b, c));
          }
          if (lo >= 0 && side(a, b, q) < 0) return false;  // all on the left: q must be too
          if (hi <= 0 && side(a, b, q) > 0) return false;
        }
      return true;
    };
    for (int query = 0; query < 20; ++query) {
      const Eigen::Vector2d q(*rc::gen::inRange(-14, 15), *rc::gen::inRange(-14, 15));
      RC_ASSERT(insideConvexHullOf(points, q) == inside(q));
    }
  });
}

namespace {

/// The shipped humanoid standing straight with both soles flat on z = 0, and the quality
/// set-up of its mapping (soles from the file).
struct Standing {
  Model model = humanoid();
  MappingFile file = loadMapping((test::sourceDir() / "configs/retarget_humanoid.yaml").string());
  Motion motion = ProceduralHumanMotion{}.record(0.1, 100.0);
  LinkMap map = resolveMapping(file, model, motion);
  Eigen::VectorXd s = Eigen::VectorXd::Zero(model.variableCount());
  Pose base;
  QualitySetup setup;

  Standing() {
    Data data(model);
    forwardKinematics(model, data, Pose{}, s);
    base.p.z() = -updateFramePlacement(model, data, model.frameIndex("l_sole")).p.z();
    const std::vector<SoleRectangle> soles = test::solesOf(model, file);
    setup = QualitySetup::from(model, map, soles);
  }
};

}  // namespace

TEST_CASE("Quality: figures on postures whose answer is known", "[quality]") {
  Standing st;
  const HumanFrame& person = st.motion.frames.front();
  SECTION("flat, then sliding 1 mm a frame, then lifted 3 mm") {
    MotionQuality q(st.model, st.setup);
    Pose base = st.base;
    for (int k = 0; k < 10; ++k) {
      base.p.x() = st.base.p.x() + 1e-3 * k;
      q.add(0.01 * k, base, st.s, person);
    }
    base.p.z() += 3e-3;
    q.add(0.1, base, st.s, person);
    const ClipQuality& c = q.clip();
    CHECK(q.frames()[0].cornersDown == 8);
    CHECK(q.frames()[0].supported);
    CHECK(q.frames()[0].stanceTilt < 1e-12);
    CHECK(q.frames()[0].penetration < 1e-12);
    CHECK(c.supported == 10);
    CHECK(c.flight == 1);                              // lifted: no corner within 2 mm
    CHECK(c.skate == Approx(9e-3).margin(1e-12));      // 9 steps of 1 mm while down
    CHECK(c.skateSpeed == Approx(0.1).epsilon(1e-9));  // 1 mm per 10 ms
    CHECK(c.pointOrEdge == 0);
    CHECK(c.feetCrossed == 0);
    CHECK(c.velocityExceeded == 0);
  }
  SECTION("rocked onto the soles' outer edges, tilted 5 degrees, 1 mm into the ground") {
    MotionQuality q(st.model, st.setup);
    Pose base = st.base;
    // Tilt about the x axis through the left soles' outer edge: the left foot's outer corners
    // stay down, every other corner rises; then the whole robot sinks 1 mm.
    Data data(st.model);
    forwardKinematics(st.model, data, st.base, st.s);
    const Pose sole = updateFramePlacement(st.model, data, st.model.frameIndex("l_sole"));
    const Vector3 edge = sole.act(Vector3(0, 0.5 * st.file.feet[0].width, 0));
    const Matrix3 tilt = axisAngle(Vector3::UnitX(), -5 * kPi / 180);  // the rest rises
    base.R = tilt;
    base.p = edge + tilt * (st.base.p - edge);
    base.p.z() -= 1e-3;
    q.add(0, base, st.s, person);
    const FrameQuality& f = q.frames()[0];
    CHECK(f.cornersDown == 2);
    CHECK_FALSE(f.supported);  // an edge holds nothing up
    CHECK(q.clip().pointOrEdge == 1);
    CHECK(f.stanceTilt == Approx(5 * kPi / 180).epsilon(1e-9));
    CHECK(f.penetration == Approx(1e-3).epsilon(1e-6));
  }
  // A joint's speed is measured against the limits the run enforced: a mapping's limits (the
  // one-for-all `joint_velocity_limit`, or a joint's own) replace the model's (the human models'
  // 1 rad/s placeholders), and a figure against the model's would count frames the run kept
  // within its limits.
  SECTION("joint speed against the model's limits, and against the limits a run enforced") {
    const int knee = st.model.findVariable("l_knee");
    REQUIRE(knee >= 0);
    const double modelLimit = st.model.variable(knee).limits.velocity;
    REQUIRE(modelLimit > 0);
    REQUIRE(std::isfinite(modelLimit));
    const auto speedOf = [&](Eigen::VectorXd limits, double speed) {
      QualitySetup setup = st.setup;
      setup.velocityLimits = std::move(limits);
      MotionQuality q(st.model, setup);
      Eigen::VectorXd s = st.s;
      for (int k = 0; k < 3; ++k) {
        s[knee] = 0.2 + speed * 0.01 * k;
        q.add(0.01 * k, st.base, s, person);
      }
      return std::pair{q.frames().back().speedRatio, q.clip().velocityExceeded};
    };
    const double speed = 1.5 * modelLimit;
    CHECK(speedOf({}, speed).first == Approx(1.5).epsilon(1e-9));
    CHECK(speedOf({}, speed).second == 2);
    // Only the knee's own limit counts, whatever the others' (here far below the speed).
    Eigen::VectorXd limits = Eigen::VectorXd::Constant(st.model.variableCount(), 0.1 * modelLimit);
    limits[knee] = 3.0 * modelLimit;
    CHECK(speedOf(limits, speed).first == Approx(0.5).epsilon(1e-9));
    CHECK(speedOf(limits, speed).second == 0);
    limits[knee] = 0.5 * modelLimit;
    CHECK(speedOf(limits, speed).first == Approx(3.0).epsilon(1e-9));
    CHECK(speedOf(limits, speed).second == 2);
    CHECK_THROWS_WITH(speedOf(Eigen::VectorXd::Ones(3), speed),
                      Catch::Contains("3 velocity limits for robot"));
  }
  SECTION("legs crossed by hip roll, the person's not") {
    const int lRoll = st.model.findVariable("l_hip_roll"),
              rRoll = st.model.findVariable("r_hip_roll");
    REQUIRE(lRoll >= 0);
    REQUIRE(rRoll >= 0);
    // Whichever sign of roll brings each foot across the body: found from the feet's lateral
    // order in the base frame, computed here.
    Data data(st.model);
    const auto posture = [&](double left, double right) {
      Eigen::VectorXd s = st.s;
      s[lRoll] = left;
      s[rRoll] = right;
      return s;
    };
    const auto footGap = [&](const Eigen::VectorXd& s) {  // left foot − right foot along y
      forwardKinematics(st.model, data, Pose{}, s);
      return updateFramePlacement(st.model, data, st.model.frameIndex("l_foot")).p.y() -
             updateFramePlacement(st.model, data, st.model.frameIndex("r_foot")).p.y();
    };
    REQUIRE(footGap(st.s) > 0);  // left is +y for this robot
    Eigen::VectorXd s;
    for (const double l : {-0.4, 0.4})
      for (const double r : {-0.4, 0.4})
        if (footGap(posture(l, r)) < 0) s = posture(l, r);
    REQUIRE(s.size() == st.s.size());  // some roll of each hip brings its foot across
    MotionQuality q(st.model, st.setup);
    q.add(0, st.base, st.s, person);
    q.add(0.01, st.base, s, person);
    CHECK_FALSE(q.frames()[0].feetCrossed);
    CHECK(q.frames()[1].feetCrossed);
    // The person crossing too: not counted.
    HumanFrame crossedPerson = person;
    const int lf = st.motion.findSegment("LeftFoot"), rf = st.motion.findSegment("RightFoot");
    std::swap(crossedPerson.positions[std::size_t(lf)], crossedPerson.positions[std::size_t(rf)]);
    MotionQuality both(st.model, st.setup);
    both.add(0, st.base, s, crossedPerson);
    CHECK_FALSE(both.frames()[0].feetCrossed);
  }
}

// What `--metrics` writes is measured from memory as each frame is written; a user measures the
// CSV. The two must agree: guards the file's exactness and the figures' independence from
// anything but the written postures. Then the balance's own figures, from the file alone.
TEST_CASE("Quality: the figures from the written CSV equal those from memory", "[quality][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the CSV-against-memory figures");
    return;
  }
  const Model model =
      loadUrdf((test::sharedData() / "robots/icub/iCubGazeboV2_5.urdf").string(), Base::Floating);
  const MappingFile file = loadMapping((test::sourceDir() / "configs/icub.yaml").string());
  const Motion motion = readBvh((test::sharedData() / "motions/bvh/02_01.bvh").string());
  const LinkMap map = resolveMapping(file, model, motion);
  const std::vector<SoleRectangle> soles = test::solesOf(model, file);
  const QualitySetup setup = QualitySetup::from(model, map, soles);
  MotionQuality memory(model, setup);
  std::ostringstream csv;
  JointCsvWriter writer(csv, model);
  std::vector<const HumanFrame*> people;
  OfflineOptions o;
  o.contacts = o.balance = true;
  retargetMotion<LogMap>(
      model, file, map, motion, 0.0,
      [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& s) {
        writer.write(f.time, base, s);
        Quaternion q(base.R);
        memory.add(f.time, Pose{q.normalized().toRotationMatrix(), base.p}, s, f);
        people.push_back(&f);
      },
      o);
  const JointTrajectory t = parseJointCsv(csv.str(), "02_01.csv");
  const std::vector<Eigen::VectorXd> joints = jointsInModelOrder(t, model, "02_01.csv");
  REQUIRE(t.frameCount() == int(people.size()));
  MotionQuality file_(model, setup);
  for (int k = 0; k < t.frameCount(); ++k) file_.add(t.time[k], t.base[k], joints[k], *people[k]);
  const ClipQuality &a = memory.clip(), &b = file_.clip();
  std::printf(
      "02_01 onto iCub, balance: CoM over the ground support %ld of %ld frames, %ld on a "
      "point or edge, skating %.1f mm, stance tilt %.1f deg, feet crossed %ld\n",
      b.supported, b.frames, b.pointOrEdge, 1000 * b.skate, b.stanceTilt * 180 / kPi,
      b.feetCrossed);
  CHECK(a.frames == b.frames);
  CHECK(a.supported == b.supported);
  CHECK(a.flight == b.flight);
  CHECK(a.pointOrEdge == b.pointOrEdge);
  CHECK(a.feetCrossed == b.feetCrossed);
  CHECK(a.handsCrossed == b.handsCrossed);
  CHECK(a.skate == Approx(b.skate).margin(1e-12));
  CHECK(a.stanceTilt == Approx(b.stanceTilt).margin(1e-12));
  CHECK(a.penetration == Approx(b.penetration).margin(1e-12));
  CHECK(a.baseTiltMax == Approx(b.baseTiltMax).margin(1e-12));
  CHECK(a.velocityExceeded == b.velocityExceeded);
  CHECK(a.accelerationSpikes == b.accelerationSpikes);
  // The balance measured from the ground, from the file alone: the CoM over the soles that are
  // down on every frame, no sole on a corner or an edge, no corner sliding 2 mm, none tilted or
  // in the ground (measured: 343 of 343, 1.4 mm, 0.0°, 0.0 mm).
  CHECK(b.supported == b.frames);
  CHECK(b.flight == 0);
  CHECK(b.pointOrEdge == 0);
  CHECK(b.skate < 0.002);
  CHECK(b.stanceTilt < 2 * kPi / 180);
  CHECK(b.penetration < 0.001);
  CHECK(b.feetCrossed == 0);
}
