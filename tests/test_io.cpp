// Motion readers. What each test guards:
//  - the shared recordings parse with the counts their sources state (frames, segments,
//    calibration frames), with unit quaternions and increasing times;
//  - MVNX angular velocities are world-frame: they agree with central differences of the
//    orientations (catches a body-frame or left/right-multiplication mix-up);
//  - BVH: channel orders, Euler composition and the Y-up → Z-up turn, against orientations
//    composed independently (Eigen AngleAxis) for random skeletons and channel orders;
//  - the three CMU conventions get the canonical segment names;
//  - malformed files fail with the file, the line and what is wrong.

#include <catch2/catch.hpp>
#include <random>
#include <sstream>

#include "retarget/io/bvh.hpp"
#include "retarget/io/mvnx.hpp"
#include "retarget/lie/random.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

std::filesystem::path motions() {
  return test::sharedData() / "motions";
}
bool haveMotions() {
  return std::filesystem::is_directory(motions());
}

void checkWellFormed(const Motion& m) {
  REQUIRE(!m.frames.empty());
  for (std::size_t k = 0; k < m.frames.size(); ++k) {
    const HumanFrame& f = m.frames[k];
    REQUIRE(f.segmentCount() == m.segmentCount());
    if (k > 0) REQUIRE(f.time > m.frames[k - 1].time);
    for (int i = 0; i < f.segmentCount(); ++i) {
      REQUIRE(std::abs(f.orientations[i].norm() - 1.0) < 1e-9);
      REQUIRE(f.angularVelocities[i].allFinite());
      REQUIRE(f.positions[i].allFinite());
    }
  }
}

}  // namespace

TEST_CASE("MVNX: the shared recordings, counts and world-frame angular velocities", "[io]") {
  if (!haveMotions()) {
    WARN("../shared/data is absent: skipping the MVNX recordings");
    return;
  }
  const Motion v4 = readMvnx((motions() / "mvnx/test_mocap.mvnx").string());
  CHECK(v4.format == "MVNX 4");
  CHECK(v4.segmentCount() == 23);
  CHECK(v4.segments == mvnSegmentNames());
  CHECK(v4.frames.size() == 112);
  CHECK(v4.frameRate == 60.0);
  CHECK(v4.footContacts.size() == 112);
  REQUIRE(v4.calibrationFrames.size() == 3);
  CHECK(v4.findCalibrationFrame("identity") != nullptr);
  CHECK(v4.findCalibrationFrame("tpose") != nullptr);
  CHECK(v4.findCalibrationFrame("tpose-isb") != nullptr);
  CHECK(v4.frames.back().time == Approx(1.850));
  checkWellFormed(v4);

  // The file's angular velocities against central differences of its orientations (world
  // frame: ω = log(R(t+h) R(t−h)ᵀ) / 2h), over the instrumented upper body.
  double difference = 0, bodyDifference = 0, magnitude = 0;
  for (std::size_t k = 1; k + 1 < v4.frames.size(); ++k)
    for (const char* name : {"T8", "Head", "RightUpperArm", "RightForeArm", "LeftForeArm"}) {
      const int i = v4.segmentIndex(name);
      const Matrix3 a = v4.frames[k + 1].orientations[i].toRotationMatrix();
      const Matrix3 b = v4.frames[k - 1].orientations[i].toRotationMatrix();
      const double span = v4.frames[k + 1].time - v4.frames[k - 1].time;
      const Vector3 fd = log(a * b.transpose()) / span;
      difference += (fd - v4.frames[k].angularVelocities[i]).norm();
      // The other reading, ω in the segment frame, for contrast.
      const Matrix3 R = v4.frames[k].orientations[i].toRotationMatrix();
      bodyDifference += (R.transpose() * fd - v4.frames[k].angularVelocities[i]).norm();
      magnitude += v4.frames[k].angularVelocities[i].norm();
    }
  CAPTURE(difference, bodyDifference, magnitude);
  // 60 Hz differences of a noisy recording agree to about 15 %; the body-frame reading does not.
  CHECK(difference < 0.25 * magnitude);
  CHECK(difference < 0.5 * bodyDifference);

  const Motion v3 = readMvnx((motions() / "mvnx/Meri-020.mvnx").string());
  CHECK(v3.format == "MVNX 3");
  CHECK(v3.segments == mvnSegmentNames());
  CHECK(v3.frames.size() == 4);
  CHECK(v3.frameRate == 240.0);
  CHECK(v3.findCalibrationFrame("npose") != nullptr);
  CHECK(v3.findCalibrationFrame("tpose") != nullptr);
  CHECK(v3.frames[0].positions[0].z() == Approx(0.930272));
  checkWellFormed(v3);
}

namespace {

std::string tinyMvnx(const std::string& orientation, const std::string& extra = "") {
  return "<?xml version=\"1.0\"?>\n<mvnx version=\"4\">\n<subject frameRate=\"60\">\n"
         "<segments><segment label=\"Pelvis\"/><segment label=\"T8\"/></segments>\n"
         "<frames>\n<frame time=\"0\" type=\"normal\">\n<orientation>" +
         orientation + "</orientation>\n" + extra +
         "</frame>\n<frame time=\"17\" type=\"normal\">\n"
         "<orientation>1 0 0 0 1 0 0 0</orientation>\n</frame>\n</frames>\n</subject>\n</mvnx>\n";
}

}  // namespace

TEST_CASE("MVNX: malformed input names the file, the line and the fault", "[io]") {
  const Motion ok = readMvnxString(tinyMvnx("1 0 0 0 0.7071068 0 0 0.7071068"), "ok.mvnx");
  CHECK(ok.frames.size() == 2);
  CHECK(ok.frames[1].time == Approx(0.017));
  // Missing angular velocities come from the orientations: T8 turns 90° about z in 17 ms.
  CHECK(ok.frames[0].angularVelocities[1].z() == Approx(-kPi / 2 / 0.017).epsilon(1e-6));

  CHECK_THROWS_WITH(
      readMvnxString(tinyMvnx("1 0 0 0 1 0 0"), "short.mvnx"),
      Catch::Contains("short.mvnx:7") && Catch::Contains("expected 8 numbers, got 7"));
  CHECK_THROWS_WITH(readMvnxString(tinyMvnx("1 0 0 0 nan 0 0 0"), "nan.mvnx"),
                    Catch::Contains("nan.mvnx:7"));
  CHECK_THROWS_WITH(readMvnxString(tinyMvnx("1 0 0 0 2 0 0 0"), "norm.mvnx"),
                    Catch::Contains("'T8'") && Catch::Contains("norm"));
  CHECK_THROWS_WITH(
      readMvnxString(tinyMvnx("1 0 0 0 1 0 0 0", "<position>1 2</position>\n"), "pos.mvnx"),
      Catch::Contains("<position>") && Catch::Contains("expected 6"));
  std::string truncated = tinyMvnx("1 0 0 0 1 0 0 0");
  truncated.resize(truncated.size() / 2);
  CHECK_THROWS_WITH(readMvnxString(truncated, "cut.mvnx"), Catch::Contains("malformed XML"));
  // Found by fuzz_mvnx: a frameRate that is not a number was read as 0 and passed on.
  std::string rate = tinyMvnx("1 0 0 0 1 0 0 0");
  rate.replace(rate.find("\"60\""), 4,
               "\"\x19"
               "60\"");
  CHECK_THROWS_WITH(readMvnxString(rate, "rate.mvnx"),
                    Catch::Contains("rate.mvnx:3") && Catch::Contains("frameRate"));
  std::string negative = tinyMvnx("1 0 0 0 1 0 0 0");
  negative.replace(negative.find("\"60\""), 4, "\"-60\"");
  CHECK_THROWS_WITH(readMvnxString(negative, "negative.mvnx"), Catch::Contains("frameRate"));
  std::string close = tinyMvnx("1 0 0 0 0.7071068 0 0 0.7071068");
  close.replace(close.find("time=\"17\""), 9, "time=\"1e-320\"");
  CHECK_THROWS_WITH(readMvnxString(close, "close.mvnx"), Catch::Contains("too close"));
  CHECK_THROWS_WITH(readMvnx("/nonexistent/file.mvnx"), Catch::Contains("cannot open"));
}

namespace {

/// A random chain skeleton as BVH text, with each joint's rotation channels in a random order,
/// and the world orientations its frames should give, composed independently with Eigen's
/// AngleAxis in BVH's Y-up world and then turned to Z-up.
struct RandomBvh {
  std::string text;
  std::vector<std::vector<Matrix3>> expected;  // [frame][joint]
};

RandomBvh randomBvh(std::mt19937_64& rng, int joints, int frames) {
  const char* axes = "XYZ";
  std::vector<std::array<int, 3>> orders;
  std::ostringstream h;
  h.precision(17);
  h << "HIERARCHY\n";
  for (int j = 0; j < joints; ++j) {
    std::array<int, 3> order = {0, 1, 2};
    std::shuffle(order.begin(), order.end(), rng);
    orders.push_back(order);
    h << (j == 0 ? "ROOT" : "JOINT") << " j" << j << "\n{\n OFFSET 0 " << (j == 0 ? 0 : 10)
      << " 0\n CHANNELS " << (j == 0 ? 6 : 3) << (j == 0 ? " Xposition Yposition Zposition" : "");
    for (int a : order) h << " " << axes[a] << "rotation";
    h << "\n";
  }
  h << "End Site\n{\n OFFSET 0 5 0\n}\n";
  for (int j = 0; j < joints; ++j) h << "}\n";
  h << "MOTION\nFrames: " << frames << "\nFrame Time: 0.01\n";
  Matrix3 C;
  C << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  RandomBvh out;
  for (int k = 0; k < frames; ++k) {
    h << uniformIn(rng, -5, 5) << " " << uniformIn(rng, 10, 20) << " " << uniformIn(rng, -5, 5);
    Eigen::Quaterniond world = Eigen::Quaterniond::Identity();
    std::vector<Matrix3> expected;
    for (int j = 0; j < joints; ++j) {
      Eigen::Quaterniond local = Eigen::Quaterniond::Identity();
      for (int a : orders[j]) {
        const double degrees = uniformIn(rng, -170, 170);
        h << " " << degrees;
        local =
            local * Eigen::Quaterniond(Eigen::AngleAxisd(degrees * kPi / 180, Vector3::Unit(a)));
      }
      world = world * local;
      expected.push_back(C * world.toRotationMatrix() * C.transpose());
    }
    h << "\n";
    out.expected.push_back(expected);
  }
  out.text = h.str();
  return out;
}

}  // namespace

TEST_CASE("BVH: channel orders, Euler composition and the Z-up turn, on random skeletons", "[io]") {
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const RandomBvh bvh = randomBvh(rng, 1 + trial % 5, 8);
    const Motion m = readBvhString(bvh.text, "random.bvh");
    REQUIRE(m.frames.size() == 8);
    CHECK(m.frameRate == Approx(100.0));
    for (std::size_t k = 0; k < m.frames.size(); ++k)
      for (int j = 0; j < m.segmentCount(); ++j)
        CHECK(angleBetween(m.frames[k].orientations[j].toRotationMatrix(), bvh.expected[k][j]) <
              1e-9);
  }
}

TEST_CASE("BVH: the CMU clips in three conventions, canonical names, metres, Z up", "[io]") {
  if (!haveMotions()) {
    WARN("../shared/data is absent: skipping the CMU clips");
    return;
  }
  const std::vector<std::pair<std::string, int>> clips = {
      {"02_01.bvh", 343},     {"05_06.bvh", 885},     {"13_26.bvh", 3029},
      {"05_14_daz.bvh", 643}, {"10_02_daz.bvh", 591}, {"13_32_daz.bvh", 337},
      {"16_36_daz.bvh", 190}, {"131_03.bvh", 1102}};
  for (const auto& [name, frames] : clips) {
    CAPTURE(name);
    const Motion m = readBvh((motions() / "bvh" / name).string());
    CHECK(int(m.frames.size()) == frames);
    CHECK(m.frameRate == Approx(120.0).epsilon(1e-3));
    CHECK(m.format.find("unrecognised") == std::string::npos);
    for (const char* segment :
         {"Pelvis", "T8", "Head", "RightUpperArm", "RightForeArm", "RightHand", "LeftUpperArm",
          "LeftForeArm", "LeftHand", "RightUpperLeg", "RightLowerLeg", "RightFoot", "LeftUpperLeg",
          "LeftLowerLeg", "LeftFoot"})
      CHECK(m.findSegment(segment) >= 0);
    checkWellFormed(m);
    // Z up, metres: the head is above the pelvis and the feet below it, a person's height apart.
    const HumanFrame& rest = *m.findCalibrationFrame("rest");
    const double head = rest.positions[m.segmentIndex("Head")].z();
    const double pelvis = rest.positions[m.segmentIndex("Pelvis")].z();
    const double foot = rest.positions[m.segmentIndex("LeftFoot")].z();
    CAPTURE(head, pelvis, foot);
    CHECK(head > pelvis);
    CHECK(foot < pelvis);
    CHECK(head - foot > 1.2);
    CHECK(head - foot < 2.0);
  }
}

TEST_CASE("BVH: malformed input names the file, the line and the fault", "[io]") {
  const std::string good =
      "HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
      "Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\n"
      "Frame Time: 0.5\n0 0 0 0 0 0\n0 0 0 10 0 0\n";
  CHECK(readBvhString(good, "good.bvh").frames.size() == 2);
  std::string missing = good;
  missing.resize(missing.size() - 4);  // the last row loses a channel
  CHECK_THROWS_WITH(readBvhString(missing, "missing.bvh"), Catch::Contains("missing.bvh") &&
                                                               Catch::Contains("frame 1") &&
                                                               Catch::Contains("expected 6"));
  std::string unknown = good;
  unknown.replace(unknown.find("Zrotation"), 9, "Wrotation");
  CHECK_THROWS_WITH(
      readBvhString(unknown, "unknown.bvh"),
      Catch::Contains("unknown.bvh:5") && Catch::Contains("unknown channel 'Wrotation'"));
  std::string text = good;
  text.replace(text.find("0 0 0 10"), 1, "x");
  CHECK_THROWS_WITH(readBvhString(text, "text.bvh"),
                    Catch::Contains("text.bvh:15") && Catch::Contains("'x'"));
  std::string braces = good;
  braces.erase(braces.find("}\nMOTION"), 1);
  CHECK_THROWS_WITH(readBvhString(braces, "braces.bvh"), Catch::Contains("braces.bvh"));
  std::string extra = good + "1 2 3\n";
  CHECK_THROWS_WITH(readBvhString(extra, "extra.bvh"), Catch::Contains("more values"));
  // Found by fuzz_bvh: a form feed or vertical tab (blank to isspace) hung the tokenizer.
  std::string feed = good;
  feed.replace(feed.find("\n{"), 1, "\f\v");
  CHECK(readBvhString(feed, "feed.bvh").frames.size() == 2);
  // Found by fuzz_bvh: a finite 1e308° overflowed to ∞ in the conversion to radians (NaN
  // orientations); a finite 1e308 position overflows in the sum with its offset.
  std::string huge = good;
  huge.replace(huge.find("0 0 0 10 0 0"), 12, "0 0 0 1.01e308 0 0");
  const Motion wrapped = readBvhString(huge, "huge.bvh");
  CHECK(wrapped.frames[1].orientations[0].coeffs().allFinite());
  CHECK(std::abs(wrapped.frames[1].orientations[0].norm() - 1.0) < 1e-12);
  std::string far = good;
  far.replace(far.find("0 0 0 10 0 0"), 12, "1.7e308 0 0 10 0 0");
  far.replace(far.find("OFFSET 0 0 0"), 12, "OFFSET 1.7e308 0 0");
  CHECK_THROWS_WITH(readBvhString(far, "far.bvh"), Catch::Contains("out of range"));
}
