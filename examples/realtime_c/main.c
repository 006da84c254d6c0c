/* realtime_demo: the casice generated C in a plain C program, the way a simulator calls it.
 *
 * Reads a start point written by `casice codegen` (trim_point.txt), checks that it belongs to
 * the same model (the model hash: any build of that model, -O2 or -O3, accepts it), then
 * steps casice_step_checked at 50 Hz against the wall clock (clock_nanosleep on an absolute
 * schedule), applying the elevator doublet of the shipped scenario elevator_doublet (so
 * `casice simulate elevator_doublet` reproduces the run), printing the state once a second
 * and the frame timing at the end. No Python at run time.
 *
 *   realtime_demo TRIM_FILE [--seconds S] [--fast] [--bench N]
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "casice_model.h"

/* 2 deg in radians, as the scenario's amplitude_deg = -2.0 is converted at load */
#define DOUBLET_RAD 0.03490658503988659

static int index_of(const char *const *names, int n, const char *name) {
  int i;
  for (i = 0; i < n; ++i) if (strcmp(names[i], name) == 0) return i;
  return -1;
}

static int read_trim(const char *path, double *xs, double *u, double *p) {
  char line[512], kind[16], name[64], hash[80] = "";
  int nxs = 0, nu = 0, np = 0;
  double v;
  FILE *f = fopen(path, "r");
  if (!f) { fprintf(stderr, "realtime_demo: cannot open %s\n", path); return 1; }
  while (fgets(line, sizeof line, f)) {
    if (line[0] == '#' || line[0] == '\n') continue;
    if (sscanf(line, "model_hash %79s", hash) == 1) continue;
    if (sscanf(line, "%15s %63s %lf", kind, name, &v) != 3) continue;
    if (!strcmp(kind, "xs")) {
      int i = index_of(CASICE_STATE_NAMES, CASICE_NXS, name);
      if (i >= 0) { xs[i] = v; ++nxs; }
    } else if (!strcmp(kind, "u")) {
      int i = index_of(CASICE_INPUT_NAMES, CASICE_NU, name);
      if (i >= 0) { u[i] = v; ++nu; }
    } else if (!strcmp(kind, "p")) {
      int i = index_of(CASICE_PARAM_NAMES, CASICE_NP, name);
      if (i >= 0) { p[i] = v; ++np; }
    }
  }
  fclose(f);
  if (strcmp(hash, casice_model_hash()) != 0) {
    fprintf(stderr, "realtime_demo: %s was written for model %.12s, this build is %.12s: "
            "rerun casice codegen\n", path, hash, casice_model_hash());
    return 1;
  }
  if (nxs != CASICE_NXS || nu != CASICE_NU || np != CASICE_NP) {
    fprintf(stderr, "realtime_demo: %s is incomplete (%d states, %d inputs, %d params)\n",
            path, nxs, nu, np);
    return 1;
  }
  return 0;
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double) t.tv_sec + 1e-9 * (double) t.tv_nsec;
}

static int cmp(const void *a, const void *b) {
  double x = *(const double *) a, y = *(const double *) b;
  return (x > y) - (x < y);
}

int main(int argc, char **argv) {
  double xs[CASICE_NXS], xn[CASICE_NXS], u0[CASICE_NU], u[CASICE_NU], p[CASICE_NP];
  double y[CASICE_NY], seconds = 10.0, *late;
  long n, k, bench = 0, overruns = 0;
  int fast = 0, i;
  struct timespec rel;
  double t0;
  if (argc < 2) {
    fprintf(stderr, "usage: %s TRIM_FILE [--seconds S] [--fast] [--bench N]\n", argv[0]);
    return 2;
  }
  for (i = 2; i < argc; ++i) {
    if (!strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = atof(argv[++i]);
    else if (!strcmp(argv[i], "--fast")) fast = 1;
    else if (!strcmp(argv[i], "--bench") && i + 1 < argc) bench = atol(argv[++i]);
    else { fprintf(stderr, "realtime_demo: unknown option %s\n", argv[i]); return 2; }
  }
  if (read_trim(argv[1], xs, u0, p)) return 1;
  printf("model %s\nhash  %.16s  dt %.3f s\n", casice_model_describe(), casice_model_hash(),
         CASICE_DT);
  if (bench > 0) { /* steps per second of the generated step in a C loop */
    double t = now_s();
    casice_step_n(bench, xs, u0, p);
    t = now_s() - t;
    printf("bench %ld steps in %.4f s: %.0f steps/s (V = %.3f m/s)\n", bench, t, bench / t,
           xs[CASICE_XS_V]);
    return 0;
  }
  n = (long) (seconds / CASICE_DT + 0.5);
  late = calloc((size_t) (n > 0 ? n : 1), sizeof *late);
  if (!late) return 1;
  clock_gettime(CLOCK_MONOTONIC, &rel);
  t0 = now_s();
  for (k = 0; k < n; ++k) {
    double t = k * CASICE_DT, start, end;
    if (!fast) { /* wait for this frame's release time (absolute: no drift) */
      long ns = (long) (k * (CASICE_DT * 1e9));
      struct timespec at = rel;
      at.tv_sec += ns / 1000000000L;
      at.tv_nsec += ns % 1000000000L;
      if (at.tv_nsec >= 1000000000L) { at.tv_sec += 1; at.tv_nsec -= 1000000000L; }
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, NULL);
    }
    start = now_s();
    late[k] = fast ? 0.0 : start - (t0 + t);
    /* the "pilot": scenario elevator_doublet, 2 deg nose up (trailing edge up: de < 0) for
     * 1 s from t = 1 s, then 2 deg nose down for 1 s; inputs held over each step */
    for (i = 0; i < CASICE_NU; ++i) u[i] = u0[i];
    if (t >= 1.0 && t < 2.0) { u[CASICE_U_de_L] -= DOUBLET_RAD; u[CASICE_U_de_R] -= DOUBLET_RAD; }
    if (t >= 2.0 && t < 3.0) { u[CASICE_U_de_L] += DOUBLET_RAD; u[CASICE_U_de_R] += DOUBLET_RAD; }
    {
      int where = -1, rc = casice_step_checked(xs, u, p, xn, &where);
      if (rc != CASICE_OK) {
        fprintf(stderr, "realtime_demo: step at t = %.2f s failed: %s (entry %d)\n", t,
                casice_strerror(rc), where);
        return 1;
      }
    }
    for (i = 0; i < CASICE_NXS; ++i) xs[i] = xn[i];
    if ((k + 1) % 50 == 0) {
      casice_sim_outputs_eval(xs, u, p, y);
      printf("t %6.2f s  V %7.2f m/s  alpha %6.3f deg  h %8.1f m  n_z %6.3f g  "
             "stall margin %6.2f deg\n", (k + 1) * CASICE_DT, xs[CASICE_XS_V],
             xs[CASICE_XS_alpha] * 57.29578, xs[CASICE_XS_h], y[CASICE_Y_n_z],
             y[CASICE_Y_stall_margin] * 57.29578);
    }
    end = now_s();
    if (!fast && end > t0 + t + CASICE_DT) ++overruns;
  }
  if (n > 0) {
    double worst = 0;
    for (k = 0; k < n; ++k) if (late[k] > worst) worst = late[k];
    qsort(late, (size_t) n, sizeof *late, cmp);
    printf("%ld frames in %.3f s wall%s: overruns %ld, jitter median %.3f ms, worst %.3f ms\n",
           n, now_s() - t0, fast ? " (unpaced)" : "", overruns, 1e3 * late[n / 2], 1e3 * worst);
  }
  free(late);
  return 0;
}
