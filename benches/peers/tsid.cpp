// TSID's side of scripts/bench_vs_peers.sh: one controller step of TSID (C++) on a URDF,
// `computeProblemData` + `solve` + `getActuatorForces`, timed call by call on the states of
// a file the script writes, for formulations of the same task set:
//
// - `free`:    SE3 task on TOOL_FRAME (weight 1, kp 100, kd 20) + joint posture (weight 1e-3,
//              kp 10, kd 2√10), one weighted level (TSID's level 1); eiquadprog-fast;
// - `position`: the same with the SE3 task masked to its position rows;
// - `bounds`:  the same with TaskJointPosVelAccBounds (the URDF's position limits less a
//              0.05 rad margin, its velocity limits, |q̈| ≤ 50 rad/s², viability on) and
//              TaskActuationBounds (the URDF's efforts) as level-0 constraints;
// - `jbounds`: the same with TaskJointBounds (velocity limits and |q̈| ≤ 50 rad/s² turned
//              into acceleration bounds) instead of the position/velocity/acceleration task.
//
//   tsid URDF TOOL_FRAME STATES PASSES
//
// STATES: one state a line, `<set> q_1 … q_n q̇_1 … q̇_n t_1 … t_n` (set `free`: random
// inside the joint ranges; `near`: one joint near its limit, moving towards it; t: the
// state's target, benches/peers/peers.py). Every formulation runs on every state of the set
// it is timed on; before each call (not timed) the references are set to the tool pose at t
// and the posture t.
//
// Prints, per pass and kernel, `<kernel> <ns> <ns> …` (wall-clock ns of each call,
// steady_clock, as the Rust twin reads it); `active <kernel> <calls with a bound active>
// <calls>` (a level-0 inequality held at its bound, to 1e-7 relative) and `mask <kernel>
// <0|1 per call>` (the same, call by call, in the order of the timed samples); `status
// <kernel> <calls not optimal>`; and `check gravity_<i> <τ…>`: τ at rest (q̇ = 0, references at the
// current state) at the first five `free` states, which the script compares with our RNEA
// gravity. With TSID_DEBUG set, the first bound found active at each state goes to stderr.
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <tsid/formulations/inverse-dynamics-formulation-acc-force.hpp>
#include <tsid/robots/robot-wrapper.hpp>
#include <tsid/solvers/solver-HQP-factory.hpp>
#include <tsid/tasks/task-actuation-bounds.hpp>
#include <tsid/tasks/task-joint-bounds.hpp>
#include <tsid/tasks/task-joint-posVelAcc-bounds.hpp>
#include <tsid/tasks/task-joint-posture.hpp>
#include <tsid/tasks/task-se3-equality.hpp>
#include <tsid/trajectories/trajectory-base.hpp>

using Eigen::VectorXd;
using tsid::solvers::HQPData;
using tsid::solvers::HQPOutput;

namespace {

constexpr double kDt = 1e-3;
constexpr double kMargin = 0.05;
constexpr double kAccMax = 50.0;

struct State {
  std::string set;
  VectorXd q, v, t;
  pinocchio::SE3 pose;  // the tool at t
};

std::vector<State> read_states(const std::string& path, int n) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<State> states;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    State st{"", VectorXd(n), VectorXd(n), VectorXd(n), pinocchio::SE3::Identity()};
    s >> st.set;
    for (int i = 0; i < n; ++i) s >> st.q[i];
    for (int i = 0; i < n; ++i) s >> st.v[i];
    for (int i = 0; i < n; ++i) s >> st.t[i];
    if (!s) throw std::runtime_error(path + ": a line without 3n numbers");
    states.push_back(st);
  }
  return states;
}

enum class Bounds { None, PosVelAcc, Joint };

// One TSID formulation with its tasks and solver (the tasks are kept alive here: the
// formulation holds references to them).
struct Formulation {
  std::unique_ptr<tsid::InverseDynamicsFormulationAccForce> form;
  std::unique_ptr<tsid::tasks::TaskSE3Equality> ee;
  std::unique_ptr<tsid::tasks::TaskJointPosture> posture;
  std::unique_ptr<tsid::tasks::TaskJointPosVelAccBounds> pva;
  std::unique_ptr<tsid::tasks::TaskJointBounds> jb;
  std::unique_ptr<tsid::tasks::TaskActuationBounds> act;
  tsid::trajectories::TrajectorySample posture_ref;
  std::unique_ptr<tsid::solvers::SolverHQPBase> solver;

  Formulation(tsid::robots::RobotWrapper& robot, const std::string& tool, Bounds bounds,
              bool position_only = false) {
    const auto& model = robot.model();
    const int n = model.nv;
    form = std::make_unique<tsid::InverseDynamicsFormulationAccForce>("tsid", robot, false);
    ee = std::make_unique<tsid::tasks::TaskSE3Equality>("ee", robot, tool);
    ee->Kp(100.0 * VectorXd::Ones(6));
    ee->Kd(20.0 * VectorXd::Ones(6));
    if (position_only) ee->setMask((VectorXd(6) << 1, 1, 1, 0, 0, 0).finished());
    form->addMotionTask(*ee, 1.0, 1, 0.0);
    posture = std::make_unique<tsid::tasks::TaskJointPosture>("posture", robot);
    posture->Kp(10.0 * VectorXd::Ones(n));
    posture->Kd(2.0 * std::sqrt(10.0) * VectorXd::Ones(n));
    form->addMotionTask(*posture, 1e-3, 1, 0.0);
    const VectorXd lo = model.lowerPositionLimit.array() + kMargin;
    const VectorXd hi = model.upperPositionLimit.array() - kMargin;
    const VectorXd acc = kAccMax * VectorXd::Ones(n);
    if (bounds == Bounds::PosVelAcc) {
      pva = std::make_unique<tsid::tasks::TaskJointPosVelAccBounds>("pva", robot, kDt, false);
      pva->setPositionBounds(lo, hi);
      pva->setVelocityBounds(model.velocityLimit);
      pva->setAccelerationBounds(acc);
      pva->setImposeBounds(true, true, true, true);
      form->addMotionTask(*pva, 1.0, 0, 0.0);
    } else if (bounds == Bounds::Joint) {
      jb = std::make_unique<tsid::tasks::TaskJointBounds>("jb", robot, kDt);
      jb->setVelocityBounds(-model.velocityLimit, model.velocityLimit);
      jb->setAccelerationBounds(-acc, acc);
      form->addMotionTask(*jb, 1.0, 0, 0.0);
    }
    if (bounds != Bounds::None) {
      act = std::make_unique<tsid::tasks::TaskActuationBounds>("tau", robot);
      act->setBounds(-model.effortLimit, model.effortLimit);
      form->addActuationTask(*act, 1.0, 0, 0.0);
    }
    posture_ref.resize(n, n);
    solver.reset(tsid::solvers::SolverHQPFactory::createNewSolver(
        tsid::solvers::SOLVER_HQP_EIQUADPROG_FAST, "qp"));
    solver->resize(form->nVar(), form->nEq(), form->nIn());
  }

  void set_reference(const pinocchio::SE3& pose, const VectorXd& q) {
    ee->setReference(pose);
    posture_ref.setValue(q);
    posture_ref.setDerivative(VectorXd::Zero(q.size()));
    posture_ref.setSecondDerivative(VectorXd::Zero(q.size()));
    posture->setReference(posture_ref);
  }

  // One controller step: the problem at (q, v), its solution, the torques.
  const HQPOutput& step(const VectorXd& q, const VectorXd& v, const VectorXd** tau) {
    const HQPData& hqp = form->computeProblemData(0.0, q, v);
    const HQPOutput& sol = solver->solve(hqp);
    *tau = &form->getActuatorForces(sol);
    return sol;
  }

  // Whether a level-0 inequality or bound holds at one of its bounds at x.
  bool bound_active(const VectorXd& x) {
    const HQPData& hqp = form->computeProblemData(0.0, last_q, last_v);
    for (const auto& c : hqp[0]) {
      const auto& con = *c.second;
      if (con.isEquality()) continue;
      const VectorXd ax = con.isBound() ? x : VectorXd(con.matrix() * x);
      for (int i = 0; i < ax.size(); ++i) {
        const double tol = 1e-7 * std::max(1.0, std::abs(ax[i]));
        if (std::abs(ax[i] - con.lowerBound()[i]) < tol || std::abs(ax[i] - con.upperBound()[i]) < tol)
        {
          if (std::getenv("TSID_DEBUG"))
            std::cerr << con.name() << " row " << i << " ax " << ax[i] << " lb " << con.lowerBound()[i] << " ub " << con.upperBound()[i] << "\n";
          return true;
        }
      }
    }
    return false;
  }
  VectorXd last_q, last_v;
};

double now_ns() {
  return std::chrono::duration<double, std::nano>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: tsid URDF TOOL_FRAME STATES PASSES\n";
    return 2;
  }
  const std::string urdf = argv[1], tool = argv[2];
  const int passes = std::stoi(argv[4]);
  tsid::robots::RobotWrapper robot(urdf, std::vector<std::string>{}, false);
  const auto& model = robot.model();
  const int n = model.nv;
  auto states = read_states(argv[3], n);
  if (!model.existFrame(tool)) {
    std::cerr << urdf << ": no frame " << tool << "\n";
    return 1;
  }
  const auto tool_id = model.getFrameId(tool);

  pinocchio::Data pdata(model);
  for (auto& s : states) {
    pinocchio::framesForwardKinematics(model, pdata, s.t);
    s.pose = pdata.oMf[tool_id];
  }

  std::cout.precision(17);
  // Check: τ at rest with the references at the current state is gravity.
  {
    Formulation f(robot, tool, Bounds::None);
    int k = 0;
    for (const auto& s : states) {
      if (s.set != "free" || k >= 5) continue;
      pinocchio::framesForwardKinematics(model, pdata, s.q);
      f.set_reference(pdata.oMf[tool_id], s.q);
      const VectorXd* tau = nullptr;
      const VectorXd zero = VectorXd::Zero(n);
      const HQPOutput& sol = f.step(s.q, zero, &tau);
      if (sol.status != tsid::solvers::HQP_STATUS_OPTIMAL) {
        std::cerr << "TSID's check solve failed\n";
        return 1;
      }
      std::cout << "check gravity_" << k++;
      for (int i = 0; i < n; ++i) std::cout << " " << (*tau)[i];
      std::cout << "\n";
    }
  }

  struct Kernel {
    const char* name;
    Bounds bounds;
    const char* set;
    bool position_only;
  };
  const Kernel kernels[] = {{"free", Bounds::None, "free"},
                            {"position", Bounds::None, "free", true},
                            {"bounds", Bounds::PosVelAcc, "free"},
                            {"bounds_binding", Bounds::PosVelAcc, "near"},
                            {"jbounds", Bounds::Joint, "free"},
                            {"jbounds_binding", Bounds::Joint, "near"}};
  std::vector<std::unique_ptr<Formulation>> forms;
  for (const auto& k : kernels) {
    forms.emplace_back(std::make_unique<Formulation>(robot, tool, k.bounds, k.position_only));
  }
  // Pass 0 is the warm-up; the activity and status counts are taken in it.
  for (int p = 0; p <= passes; ++p) {
    for (size_t k = 0; k < forms.size(); ++k) {
      Formulation& f = *forms[k];
      std::ostringstream line;
      line.precision(6);
      line << kernels[k].name;
      int active = 0, calls = 0, bad = 0;
      std::string mask;
      for (const auto& s : states) {
        if (s.set != kernels[k].set) continue;
        const VectorXd* tau = nullptr;
        f.set_reference(s.pose, s.t);
        const double t0 = now_ns();
        const HQPOutput& sol = f.step(s.q, s.v, &tau);
        const double t1 = now_ns();
        line << " " << std::fixed << (t1 - t0);
        if (p == 0) {
          ++calls;
          if (sol.status != tsid::solvers::HQP_STATUS_OPTIMAL || !tau->allFinite()) ++bad;
          if (kernels[k].bounds != Bounds::None) {
            f.last_q = s.q;
            f.last_v = s.v;
            const VectorXd x = sol.x;
            const bool a = f.bound_active(x);
            active += a;
            mask += a ? '1' : '0';
          }
        }
      }
      if (p == 0) {
        std::cout << "active " << kernels[k].name << " " << active << " " << calls << "\n";
        std::cout << "status " << kernels[k].name << " " << bad << "\n";
        if (!mask.empty()) std::cout << "mask " << kernels[k].name << " " << mask << "\n";
      } else {
        std::cout << line.str() << "\n";
      }
    }
  }
  return 0;
}
