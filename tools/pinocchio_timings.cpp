// Pinocchio's C++ kernels on one URDF, timed the way its own benchmark/timings.cpp does: the mean
// over a batch of random configurations, one call per configuration. Built against the `pin`
// wheel of the tests' Python environment by launch_scripts/bench_pinocchio_cpp.sh, so the core's
// criterion medians can be put beside the C++ (not the Python binding's call overhead).
// With a configurations FILE (written by the core's `batch` benchmark: two little-endian u32,
// joints n and count N, then N rows of 3n doubles q, v, tau) both time the same configurations;
// "forward" is ABA there, with tau the joint torques (and the acceleration RNEA is given).
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>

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
    std::fprintf(stderr, "usage: %s robot.urdf [configurations | FILE]\n", argv[0]);
    return 2;
  }
  pinocchio::Model model;
  pinocchio::urdf::buildModel(argv[1], model);
  pinocchio::Data data(model);
  std::vector<Eigen::VectorXd> qs, vs, as;
  std::ifstream file(argc > 2 ? argv[2] : "", std::ios::binary);
  if (file) {
    uint32_t head[2] = {0, 0};
    file.read(reinterpret_cast<char*>(head), sizeof head);
    if (!file || static_cast<int>(head[0]) != model.nq) {
      std::fprintf(stderr, "%s: %u joints, the model has %d\n", argv[2], head[0], model.nq);
      return 2;
    }
    for (uint32_t k = 0; k < head[1]; ++k) {
      Eigen::VectorXd row(3 * model.nq);
      file.read(reinterpret_cast<char*>(row.data()), 3 * model.nq * sizeof(double));
      if (!file) {
        std::fprintf(stderr, "%s: short after %u rows\n", argv[2], k);
        return 2;
      }
      qs.push_back(row.head(model.nq));
      vs.push_back(row.segment(model.nq, model.nq));
      as.push_back(row.tail(model.nq));
    }
  } else {
    const int count = argc > 2 ? std::atoi(argv[2]) : 100000;
    for (int k = 0; k < count; ++k) {
      qs.push_back(pinocchio::randomConfiguration(model));
      vs.push_back(Eigen::VectorXd::Random(model.nv));
      as.push_back(Eigen::VectorXd::Random(model.nv));
    }
  }
  const int batch = static_cast<int>(qs.size());
  // Three passes; the median of each kernel's three means.
  const char* names[] = {"fk", "jacobians", "rnea", "crba", "forward"};
  std::vector<double> t[5];
  for (int pass = 0; pass < 3; ++pass) {
    t[0].push_back(mean_ns(batch, [&](int k) { pinocchio::forwardKinematics(model, data, qs[k]); }));
    t[1].push_back(mean_ns(batch, [&](int k) { pinocchio::computeJointJacobians(model, data, qs[k]); }));
    t[2].push_back(mean_ns(batch, [&](int k) { pinocchio::rnea(model, data, qs[k], vs[k], as[k]); }));
    t[3].push_back(mean_ns(batch, [&](int k) { pinocchio::crba(model, data, qs[k]); }));
    t[4].push_back(mean_ns(batch, [&](int k) { pinocchio::aba(model, data, qs[k], vs[k], as[k]); }));
  }
  std::printf("pinocchio %s, %s, nq %d, %d configurations\n", PINOCCHIO_VERSION, argv[1], model.nq, batch);
  for (int i = 0; i < 5; ++i) {
    std::sort(t[i].begin(), t[i].end());
    std::printf("%-10s %8.1f ns\n", names[i], t[i][1]);
  }
  return 0;
}
