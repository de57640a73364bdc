// Pinocchio's C++ kernels on one URDF, timed the way its own benchmark/timings.cpp does: the mean
// over a batch of random configurations, one call per configuration. Built against the `pin`
// wheel of the tests' Python environment by launch_scripts/bench_pinocchio_cpp.sh, so the core's
// criterion medians can be put beside the C++ (not the Python binding's call overhead).
#include <chrono>
#include <cstdio>
#include <vector>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>

template <typename F>
double mean_ns(int batch, F f) {
  auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < batch; ++k) f(k);
  auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / batch;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s robot.urdf [configurations]\n", argv[0]);
    return 2;
  }
  const int batch = argc > 2 ? std::atoi(argv[2]) : 100000;
  pinocchio::Model model;
  pinocchio::urdf::buildModel(argv[1], model);
  pinocchio::Data data(model);
  std::vector<Eigen::VectorXd> qs(batch), vs(batch), as(batch);
  for (int k = 0; k < batch; ++k) {
    qs[k] = pinocchio::randomConfiguration(model);
    vs[k] = Eigen::VectorXd::Random(model.nv);
    as[k] = Eigen::VectorXd::Random(model.nv);
  }
  // Three passes; the median of each kernel's three means.
  const char* names[] = {"fk", "jacobians", "rnea", "crba"};
  std::vector<double> t[4];
  for (int pass = 0; pass < 3; ++pass) {
    t[0].push_back(mean_ns(batch, [&](int k) { pinocchio::forwardKinematics(model, data, qs[k]); }));
    t[1].push_back(mean_ns(batch, [&](int k) { pinocchio::computeJointJacobians(model, data, qs[k]); }));
    t[2].push_back(mean_ns(batch, [&](int k) { pinocchio::rnea(model, data, qs[k], vs[k], as[k]); }));
    t[3].push_back(mean_ns(batch, [&](int k) { pinocchio::crba(model, data, qs[k]); }));
  }
  std::printf("pinocchio %s, %s, nq %d, %d configurations\n", PINOCCHIO_VERSION, argv[1], model.nq, batch);
  for (int i = 0; i < 4; ++i) {
    std::sort(t[i].begin(), t[i].end());
    std::printf("%-10s %8.1f ns\n", names[i], t[i][1]);
  }
  return 0;
}
