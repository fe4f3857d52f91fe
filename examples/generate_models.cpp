// Writes the project's own models (the parametric human, the humanoid robot, and the humanoid
// with pitch-only ankles) as URDF files.
//   retarget_generate_models OUTDIR [--height M] [--mass KG]
// Without options it writes the defaults committed under models/.

#include <retarget/generators/human.hpp>
#include <retarget/generators/humanoid.hpp>
#include <retarget/generators/urdf_writer.hpp>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

namespace {

bool write(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out)
    std::cerr << "retarget_generate_models: cannot write " << path << "\n";
  else
    std::cout << "wrote " << path << "\n";
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: retarget_generate_models OUTDIR [--height M] [--mass KG]\n"
                 "  --height and --mass scale the human model (defaults 1.75 m, 70 kg)\n";
    return 2;
  }
  const std::string dir = argv[1];
  retarget::HumanParameters human;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    char* end = nullptr;
    const double value = std::strtod(argv[i + 1], &end);
    if (*end != '\0' || !(value > 0.0)) {
      std::cerr << "retarget_generate_models: " << key << " needs a positive number, got '"
                << argv[i + 1] << "'\n";
      return 2;
    }
    if (key == "--height")
      human.height = value;
    else if (key == "--mass")
      human.mass = value;
    else {
      std::cerr << "retarget_generate_models: unknown option " << key << "\n";
      return 2;
    }
  }
  // The humanoid again with ankles that pitch only: soles its ankles cannot hold flat.
  retarget::HumanoidParameters pitchOnly;
  pitchOnly.ankleRoll = false;
  pitchOnly.name = "retarget_humanoid_pitch_ankles";
  const bool ok =
      write(dir + "/retarget_human.urdf", retarget::writeUrdf(retarget::humanDescription(human))) &&
      write(dir + "/retarget_humanoid.urdf",
            retarget::writeUrdf(retarget::humanoidDescription())) &&
      write(dir + "/retarget_humanoid_pitch_ankles.urdf",
            retarget::writeUrdf(retarget::humanoidDescription(pitchOnly)));
  return ok ? 0 : 1;
}
