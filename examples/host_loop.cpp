// A host controller's loop, at 200 Hz: the few lines a controller needs to retarget a person
// onto its robot every tick. The robot is the project's generated humanoid and the person a
// procedural motion on the generated human model, so that this runs with nothing else; a real
// host loads its URDF (retarget::loadUrdf). With --listen, the person is an MVN stream (an Xsens
// suit, or `retarget replay take.mvnx --to 127.0.0.1:9763`): its first sample calibrates (the
// person stands in the N-pose), then every tick takes the newest sample, in real time.
//   retarget_host_loop [seconds] [--listen [ADDR:]PORT]

#include <retarget/live/mvn_receiver.hpp>
#include <retarget/retarget.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <thread>

using namespace retarget;

int main(int argc, char** argv) {
  double seconds = 10.0;
  std::optional<MvnReceiver> suit;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--listen" && i + 1 < argc)
      suit.emplace(UdpEndpoint::parse(argv[++i], "--listen"));
    else
      seconds = std::atof(argv[i]);
  }

  // --- set-up (may allocate, may throw) ------------------------------------------------------
  const Model robot = buildModel(humanoidDescription(), Base::Floating);
  ProceduralHumanMotion person;  // stands in for the suit

  // Which robot link follows which human segment. The segments are the MVN names, so that the
  // suit's frames can be passed as they come.
  LinkMap map;
  map.segments = mvnSegmentNames();
  const auto follow = [&](const std::string& segment, const std::string& link) {
    int index = 0;
    while (map.segments[index] != segment) ++index;
    map.links.push_back({link, index});
  };
  follow("Pelvis", "root_link");
  follow("T8", "chest");
  follow("Head", "head");
  for (const std::string side : {"Right", "Left"}) {
    const std::string s = side == "Right" ? "r_" : "l_";
    follow(side + "UpperArm", s + "upper_arm");
    follow(side + "ForeArm", s + "forearm");
    follow(side + "Hand", s + "hand");
    follow(side + "UpperLeg", s + "upper_leg");
    follow(side + "LowerLeg", s + "lower_leg");
    follow(side + "Foot", s + "foot");
  }
  // Calibration: the person in the N-pose and the robot at zero both stand with the arms along
  // the body, facing +x; Hi_R_Ri = (I_R_Hi)ᵀ · I_R_Ri for every link.
  HumanFrame frame(int(map.segments.size()));
  if (suit) {  // the stream's first sample: the person standing in the N-pose
    std::printf("waiting for an MVN stream on port %u\n", unsigned(suit->port()));
    while (!suit->latest(frame)) suit->poll(std::chrono::milliseconds(100));
    calibrateLinkMap(map, robot, Pose{}, Eigen::VectorXd::Zero(robot.variableCount()), frame);
  } else {
    calibrateLinkMap(map, robot, Pose{}, Eigen::VectorXd::Zero(robot.variableCount()),
                     person.calibrationFrame());
    person.frame(0.0, frame);
  }

  DefaultRetargeter retargeter(robot, map);
  retargeter.initialize(frame);  // heading aligned, first frame solved to convergence
  std::printf("robot '%s': %d joints, %d mapped links; initialised in %d static steps\n",
              robot.name().c_str(), robot.variableCount(), retargeter.linkCount(),
              retargeter.initializationIterations());

  // --- the loop (no allocation, no exception, no I/O inside step) -----------------------------
  const double dt = 0.005;  // the controller's period: 200 Hz
  const int ticks = static_cast<int>(seconds / dt);
  double worstStep = 0, totalStep = 0;
  int ticksNotOk = 0;
  const auto begin = std::chrono::steady_clock::now();
  for (int tick = 1; tick <= ticks; ++tick) {
    if (suit) {  // in real time: the newest sample at each tick
      std::this_thread::sleep_until(begin + std::chrono::microseconds(long(tick * dt * 1e6)));
      suit->poll();
      suit->latest(frame);
    } else {
      person.frame(tick * dt, frame);
    }
    const auto start = std::chrono::steady_clock::now();
    retargeter.setTargets(frame);
    const Status status = retargeter.step(dt);
    const double micros =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
    worstStep = std::max(worstStep, micros);
    totalStep += micros;
    if (status != Status::Ok) {  // the previous references were kept: report it
      ++ticksNotOk;
      std::fprintf(stderr, "tick %d: %s\n", tick, toString(status));
    }
    // controller.setReferences(retargeter.jointPositions(), retargeter.jointVelocities());

    if (tick % 200 == 0) {
      const Eigen::VectorXd& error = retargeter.trackingErrors();
      Eigen::Index worst = 0;
      error.maxCoeff(&worst);
      std::printf("t = %5.2f s  link error mean %5.2f deg, max %5.2f (%s)  r_elbow %6.3f rad\n",
                  tick * dt, error.mean() * 180 / kPi, error[worst] * 180 / kPi,
                  map.links[worst].robotLink.c_str(),
                  retargeter.jointPositions()[robot.variableIndex("r_elbow")]);
    }
  }
  std::printf("%d ticks: step mean %.1f us, worst %.1f us (budget at 200 Hz: 5000 us)\n", ticks,
              totalStep / ticks, worstStep);
  if (suit) {
    const MvnReceiverStatistics s = suit->statistics();
    std::printf("stream: %ld datagrams, %ld samples, %ld lost, %ld late\n", s.received,
                s.character.samples, s.character.lost, s.character.late);
  }
  return ticksNotOk == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
