// MuJoCo's side of scripts/bench_vs_peers.sh: `mj_step` on the model benches/peers/peers.py
// writes (robots/lwr4.urdf as MuJoCo loads it, the arm's geoms colliding only with a capsule
// pressed 1 cm into the top of link 4 by 1000 N/m springs), timed per 1 ms of simulated time.
//
//   mujoco MODEL.xml STEPS PASSES
//
// The arm starts at q0 = (0, π/2, 0, …) and is held by a computed-torque PD,
// `qfrc_applied = M (400 (q0 − q) − 40 q̇) + qfrc_bias` with M and the bias of the last step
// (`mj_mulM`; not timed), as the Rust twin holds it. Two kernels, each on a fresh mjData
// settled for 1 s: `mj_1ms` (timestep 1 ms, one `mj_step` per sample) and `mj_4x025` (timestep
// 0.25 ms, four `mj_step` per sample: our engine's substep length). Prints per pass
// `<kernel> <ns> …` (CLOCK_MONOTONIC, ns per sample) and `contacts <kernel> <min> <max>`
// (d->ncon after each step); exits non-zero if a step has no contact with link 4.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

static double now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

// Whether a contact of `d` touches a geom of body `body`.
static int touches(const mjModel* m, const mjData* d, int body) {
  for (int i = 0; i < d->ncon; ++i) {
    if (m->geom_bodyid[d->contact[i].geom[0]] == body ||
        m->geom_bodyid[d->contact[i].geom[1]] == body)
      return 1;
  }
  return 0;
}

// The computed-torque PD on the arm's 7 joints (the capsule's 3 slide joints come after).
static void hold(const mjModel* m, mjData* d, const double* q0, double* acc, double* tau) {
  for (int i = 0; i < m->nv; ++i) acc[i] = 0.0;
  for (int i = 0; i < 7; ++i) acc[i] = 400.0 * (q0[i] - d->qpos[i]) - 40.0 * d->qvel[i];
  mj_mulM(m, d, tau, acc);
  for (int i = 0; i < 7; ++i) d->qfrc_applied[i] = tau[i] + d->qfrc_bias[i];
}

int main(int argc, char** argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: mujoco MODEL.xml STEPS PASSES\n");
    return 2;
  }
  char err[1000] = "";
  mjModel* m = mj_loadXML(argv[1], NULL, err, sizeof err);
  if (!m) {
    fprintf(stderr, "%s: %s\n", argv[1], err);
    return 1;
  }
  const int steps = atoi(argv[2]), passes = atoi(argv[3]);
  const int link4 = mj_name2id(m, mjOBJ_BODY, "link_4");
  if (link4 < 0 || m->nv < 7) {
    fprintf(stderr, "%s: no body link_4 or fewer than 7 dofs\n", argv[1]);
    return 1;
  }
  double q0[7] = {0.0, 1.5707963267948966, 0.0, 0.0, 0.0, 0.0, 0.0};
  double* acc = calloc(m->nv, sizeof(double));
  double* tau = calloc(m->nv, sizeof(double));
  char* line = malloc((size_t)steps * 24 + 64);
  struct {
    const char* name;
    double dt;
    int per_sample;
  } kernels[] = {{"mj_1ms", 1e-3, 1}, {"mj_4x025", 2.5e-4, 4}};
  for (int k = 0; k < 2; ++k) {
    m->opt.timestep = kernels[k].dt;
    const int per = kernels[k].per_sample;
    mjData* d = mj_makeData(m);
    for (int i = 0; i < 7; ++i) d->qpos[i] = q0[i];
    mj_forward(m, d);
    for (int s = 0; s < 1000 * per; ++s) {
      hold(m, d, q0, acc, tau);
      mj_step(m, d);
    }
    int cmin = 1 << 30, cmax = 0;
    for (int p = 0; p <= passes; ++p) {
      size_t len = (size_t)sprintf(line, "%s", kernels[k].name);
      for (int s = 0; s < steps; ++s) {
        hold(m, d, q0, acc, tau);
        const double t0 = now_ns();
        for (int j = 0; j < per; ++j) mj_step(m, d);
        const double t1 = now_ns();
        len += (size_t)sprintf(line + len, " %.0f", t1 - t0);
        if (!touches(m, d, link4)) {
          fprintf(stderr, "%s: a step without contact on link_4 (ncon %d)\n", kernels[k].name, d->ncon);
          return 1;
        }
        if (d->ncon < cmin) cmin = d->ncon;
        if (d->ncon > cmax) cmax = d->ncon;
      }
      if (p > 0) printf("%s\n", line);
    }
    printf("contacts %s %d %d\n", kernels[k].name, cmin, cmax);
    mj_deleteData(d);
  }
  free(line);
  free(acc);
  free(tau);
  mj_deleteModel(m);
  return 0;
}
