// Pinocchio's side of `scripts/bench_vs_pinocchio.sh`: times RNEA, CRBA and the full
// dynamics cycle on one URDF, batch by batch, and prints one line per batch:
//
//   <kernel> <nanoseconds of thread CPU time per call>
//
// plus `check <kernel> <values...>` lines (τ, the upper triangle of M, the tool Jacobian
// and its classical acceleration) so the script can verify that both sides compute the
// same thing. The inputs (q, q̇, q̈) are the same formula as in `ours.rs`.
//
// Usage: harness URDF TOOL_FRAME CALLS_PER_BATCH BATCHES
//
// Build (the script does it): g++ -O3 -DNDEBUG (never -march=native: it crashes against
// the packaged libraries) with Pinocchio's headers and libraries from its pip packages.
// The algorithms are templates: they are compiled here, at -O3, for this harness.

#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace pin = pinocchio;

// Keeps the compiler from hoisting or discarding the work on `v`.
template <typename T> static inline void opaque(T &v) { asm volatile("" : "+m"(v) : : "memory"); }

// The shared inputs: q_k = 0.3 + 0.7 sin(1.3 k), q̇_k = 0.5 cos(0.9 k), q̈_k = sin(2.1 k + 0.4).
static void inputs(int nv, Eigen::VectorXd &q, Eigen::VectorXd &v, Eigen::VectorXd &a) {
  q.resize(nv), v.resize(nv), a.resize(nv);
  for (int k = 0; k < nv; ++k) {
    q[k] = 0.3 + 0.7 * std::sin(1.3 * k);
    v[k] = 0.5 * std::cos(0.9 * k);
    a[k] = std::sin(2.1 * k + 0.4);
  }
}

// The full cycle of issue 22: FK with (q, q̇, 0) + joint Jacobians + frame placements + CRBA
// + nonlinear effects + tool Jacobian + tool classical acceleration.
struct Cycle {
  const pin::Model &model;
  pin::Data &data;
  pin::FrameIndex tool;
  Eigen::Matrix<double, 6, Eigen::Dynamic> j;
  Eigen::VectorXd zero;
  pin::Motion acc;

  void run(const Eigen::VectorXd &q, const Eigen::VectorXd &v) {
    pin::forwardKinematics(model, data, q, v, zero);
    pin::computeJointJacobians(model, data);
    pin::updateFramePlacements(model, data);
    pin::crba(model, data, q);
    pin::nonLinearEffects(model, data, q, v);
    pin::getFrameJacobian(model, data, tool, pin::LOCAL_WORLD_ALIGNED, j);
    acc = pin::getFrameClassicalAcceleration(model, data, tool, pin::LOCAL_WORLD_ALIGNED);
  }

  // The same outputs by Pinocchio's one-pass `computeAllTerms` (placements, velocities and
  // bias accelerations, joint Jacobians, CRBA and nonlinear effects in one forward and one
  // backward sweep; it also computes the Jacobians' rates, the centre of mass and its
  // Jacobian, and the energies) + frame placements + the tool's Jacobian and acceleration.
  void run_all_terms(const Eigen::VectorXd &q, const Eigen::VectorXd &v) {
    pin::computeAllTerms(model, data, q, v);
    pin::updateFramePlacements(model, data);
    pin::getFrameJacobian(model, data, tool, pin::LOCAL_WORLD_ALIGNED, j);
    acc = pin::getFrameClassicalAcceleration(model, data, tool, pin::LOCAL_WORLD_ALIGNED);
  }
};

// The chain from the root to joint `tip`, as our loader builds it: every joint off that
// chain (the Panda's fingers) locked at zero, its body lumped into its parent's
// (`buildReducedModel`). A serial chain (the LWR) is returned unchanged.
static pin::Model chain_to(const pin::Model &full, pin::JointIndex tip) {
  const auto &chain = full.supports[tip];
  std::vector<pin::JointIndex> locked;
  for (pin::JointIndex j = 1; j < pin::JointIndex(full.njoints); ++j)
    if (std::find(chain.begin(), chain.end(), j) == chain.end()) locked.push_back(j);
  if (locked.empty()) return full;
  return pin::buildReducedModel(full, locked, Eigen::VectorXd::Zero(full.nq));
}

// CPU time of this thread (ns): unlike the wall clock, it does not count the time the
// thread waits for a core on a loaded machine.
static double thread_ns() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e9 + double(t.tv_nsec);
}

// Nanoseconds of thread CPU time per call of `f` over `calls` calls.
template <typename F> static double batch(long calls, F &&f) {
  double t0 = thread_ns();
  for (long c = 0; c < calls; ++c) f();
  return (thread_ns() - t0) / double(calls);
}

static void print_check(const char *name, const double *x, long len) {
  std::printf("check %s", name);
  for (long i = 0; i < len; ++i) std::printf(" %.17g", x[i]);
  std::printf("\n");
}

int main(int argc, char **argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s URDF TOOL_FRAME CALLS_PER_BATCH BATCHES\n", argv[0]);
    return 2;
  }
  pin::Model urdf;
  pin::urdf::buildModel(argv[1], urdf);
  if (!urdf.existFrame(argv[2])) {
    std::fprintf(stderr, "%s: no frame named `%s`\n", argv[1], argv[2]);
    return 2;
  }
  const pin::Model model = chain_to(urdf, urdf.frames[urdf.getFrameId(argv[2])].parentJoint);
  const long calls = std::atol(argv[3]);
  const int batches = std::atoi(argv[4]);
  pin::Data data(model);
  Eigen::VectorXd q, v, a;
  inputs(model.nv, q, v, a);
  Cycle cycle{model, data, model.getFrameId(argv[2]), Eigen::MatrixXd::Zero(6, model.nv),
              Eigen::VectorXd::Zero(model.nv), pin::Motion::Zero()};

  // Results for the cross-check (M: Pinocchio fills the upper triangle only).
  pin::rnea(model, data, q, v, a);
  print_check("rnea", data.tau.data(), model.nv);
  pin::crba(model, data, q);
  Eigen::VectorXd upper(model.nv * (model.nv + 1) / 2);
  for (int c = 0, k = 0; c < model.nv; ++c)
    for (int r = 0; r <= c; ++r) upper[k++] = data.M(r, c);
  print_check("crba", upper.data(), upper.size());
  cycle.run(q, v);
  print_check("jacobian", cycle.j.data(), cycle.j.size());
  Eigen::Matrix<double, 6, 1> acc;
  acc << cycle.acc.linear(), cycle.acc.angular();
  print_check("acceleration", acc.data(), 6);
  print_check("nle", data.nle.data(), model.nv);
  {
    // The one-pass cycle computes the same (checked here, before any timing).
    Eigen::MatrixXd j = cycle.j;
    const pin::Motion acc0 = cycle.acc;
    const Eigen::VectorXd nle = data.nle;
    cycle.run_all_terms(q, v);
    const double err = std::max({(cycle.j - j).cwiseAbs().maxCoeff(),
                                 (cycle.acc.toVector() - acc0.toVector()).cwiseAbs().maxCoeff(),
                                 (data.nle - nle).cwiseAbs().maxCoeff()});
    if (!(err < 1e-9)) {
      std::fprintf(stderr, "computeAllTerms differs from the sequence by %g\n", err);
      return 1;
    }
  }

  // Consecutive calls alternate between q and q + 0.01, as in ours.rs.
  Eigen::VectorXd qs[2] = {q.array() + 0.01, q};
  int flip = 0;
  auto next_q = [&]() -> const Eigen::VectorXd & {
    flip ^= 1;
    opaque(qs[flip]);
    return qs[flip];
  };
  auto rnea = [&] { pin::rnea(model, data, next_q(), v, a), opaque(data.tau); };
  auto crba = [&] { pin::crba(model, data, next_q()), opaque(data.M); };
  auto crba_world = [&] {
    pin::crba(model, data, next_q(), pin::Convention::WORLD), opaque(data.M);
  };
  auto full = [&] { cycle.run(next_q(), v), opaque(cycle.acc), opaque(cycle.j); };
  auto full_all = [&] { cycle.run_all_terms(next_q(), v), opaque(cycle.acc), opaque(cycle.j); };
  batch(calls, rnea), batch(calls, crba), batch(calls, crba_world), batch(calls, full),
      batch(calls, full_all); // warm-up
  for (int b = 0; b < batches; ++b) {
    std::printf("rnea %.3f\n", batch(calls, rnea));
    std::printf("crba %.3f\n", batch(calls, crba));
    std::printf("crba_world %.3f\n", batch(calls, crba_world));
    std::printf("cycle %.3f\n", batch(calls, full));
    std::printf("cycle_all_terms %.3f\n", batch(calls, full_all));
  }
  return 0;
}
