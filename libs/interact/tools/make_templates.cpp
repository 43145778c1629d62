// Writes the default gesture templates (the same as `imucap gesture train --sim --out FILE`).
#include "imucap/interact/evaluation.hpp"

#include <cstdio>
#include <fstream>
#include <string_view>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: interact_make_templates OUT.json | --eval\n");
    return 2;
  }
  if (std::string_view(argv[1]) == "--eval") {
    auto m = imucap::interact::defaultGestureModel();
    if (!m) return 1;
    std::printf("%s", imucap::interact::evaluateGestures(*m).toText().c_str());
    return 0;
  }
  auto model = imucap::interact::trainFromPopulation(imucap::interact::trainingPopulation());
  if (!model) {
    std::fprintf(stderr, "%s\n", model.error().describe().c_str());
    return 1;
  }
  std::ofstream(argv[1]) << model->toJson() << "\n";
  return 0;
}
