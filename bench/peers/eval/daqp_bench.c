/* DAQP's online QP on the benchmark states: the condensed mpQP of a Tessera problem
 * (min 1/2 z'Hz + (f + F theta)'z s.t. A z <= b + B theta, rows flagged as equalities with =)
 * is set up once (H factorised once), then for each state f + F theta and b + B theta are
 * written, the LDP is updated (DAQP_UPDATE_v | DAQP_UPDATE_d) and daqp_solve is called.
 *
 *   daqp_bench PROBLEM.txt STATES.txt N MODE REPS
 *
 * PROBLEM.txt: written by mpqp_to_txt.py. STATES.txt: `count ntheta`, then one state a line.
 * MODE: cold  every solve starts from an empty working set (daqp_deactivate_constraints);
 *       warm  every solve starts from the working set of the previous state's solve (DAQP's
 *             default; the states are in random order, so the previous set is a poor guess);
 *       hot   every state is solved twice, the second time from its own optimal working set;
 *             (hot - warm) / N is the cost of a solve started at the answer: a lower bound for
 *             any warm start.
 * Prints: mode, N, best ns per state over REPS passes, and the exit flag counts of the last pass.
 * Only the first N states are solved (N = 0 gives the fixed cost for instruction counts).
 * With DAQP_BENCH_DUMP=FILE, an extra untimed pass writes `exitflag z_1 ... z_nu` for each state (the
 * first nu entries of z are the controller's outputs), for checking against Tessera. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "api.h"
#include "utils.h"

static double *read_doubles(FILE *f, int n) {
    double *v = malloc(sizeof(double) * (n > 0 ? n : 1));
    for (int i = 0; i < n; i++)
        if (fscanf(f, "%lf", &v[i]) != 1) { fprintf(stderr, "short read\n"); exit(2); }
    return v;
}

static double now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e9 + t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 6) { fprintf(stderr, "usage: daqp_bench PROBLEM STATES N cold|warm|hot REPS\n"); return 2; }
    FILE *pf = fopen(argv[1], "r"), *sf = fopen(argv[2], "r");
    if (!pf || !sf) { perror("open"); return 2; }
    int n, m, p, nu;
    if (fscanf(pf, "%d %d %d %d", &n, &m, &p, &nu) != 4) return 2;
    double *H = read_doubles(pf, n * n), *f0 = read_doubles(pf, n), *F = read_doubles(pf, n * p);
    double *A = read_doubles(pf, m * n), *b0 = read_doubles(pf, m), *B = read_doubles(pf, m * p);
    double *eq = read_doubles(pf, m);
    int count, nt;
    if (fscanf(sf, "%d %d", &count, &nt) != 2 || nt != p) { fprintf(stderr, "states: bad header\n"); return 2; }
    double *states = read_doubles(sf, count * nt);
    int N = atoi(argv[3]);
    const char *mode = argv[4];
    int reps = atoi(argv[5]);
    if (N > count) N = count;
    int solves = strcmp(mode, "hot") == 0 ? 2 : 1;
    int cold = strcmp(mode, "cold") == 0;

    double *f = malloc(sizeof(double) * n), *bu = malloc(sizeof(double) * m), *bl = malloc(sizeof(double) * m);
    int *sense = calloc(m, sizeof(int));
    for (int i = 0; i < m; i++) {
        bu[i] = b0[i];
        bl[i] = eq[i] != 0 ? b0[i] : -DAQP_INF;
        sense[i] = eq[i] != 0 ? (DAQP_ACTIVE | DAQP_IMMUTABLE) : 0;
    }
    memcpy(f, f0, sizeof(double) * n);
    DAQPProblem qp = {0};
    qp.n = n; qp.m = m; qp.ms = 0; qp.H = H; qp.f = f; qp.A = A; qp.bupper = bu; qp.blower = bl; qp.sense = sense;
    DAQPWorkspace work = {0};
    DAQPResult res = {0};
    double *x = malloc(sizeof(double) * n), *lam = malloc(sizeof(double) * m);
    res.x = x; res.lam = lam;
    int flag = setup_daqp(&qp, &work, NULL);
    if (flag < 0) { fprintf(stderr, "setup_daqp failed: %d\n", flag); return 1; }

    const char *dump_path = getenv("DAQP_BENCH_DUMP");
    FILE *dump = NULL;
    int flags[16];
    double best = 1e300, checksum = 0;
    for (int r = 0; r < reps + (dump_path != NULL); r++) {
        memset(flags, 0, sizeof flags);
        if (r == reps) dump = fopen(dump_path, "w"); /* an extra, untimed pass */
        double t0 = now_ns();
        for (int k = 0; k < N; k++) {
            const double *th = states + (size_t)k * p;
            for (int i = 0; i < n; i++) {
                double s = f0[i];
                for (int j = 0; j < p; j++) s += F[i * p + j] * th[j];
                f[i] = s;
            }
            for (int i = 0; i < m; i++) {
                double s = b0[i];
                for (int j = 0; j < p; j++) s += B[i * p + j] * th[j];
                bu[i] = s;
                if (eq[i] != 0) bl[i] = s;
            }
            for (int s = 0; s < solves; s++) {
                if (cold) daqp_deactivate_constraints(&work);
                /* A negative flag: infeasibility found while forming the LDP (e.g. a row of A
                 * that is zero with b + B theta < 0); that is the solve's answer. */
                int uf = daqp_update_ldp(DAQP_UPDATE_v | DAQP_UPDATE_d, &work, &qp);
                if (uf < 0) res.exitflag = uf;
                else daqp_solve(&res, &work);
            }
            int e = res.exitflag;
            if (dump) {
                fprintf(dump, "%d", e);
                for (int i = 0; i < nu; i++) fprintf(dump, " %.17g", x[i]);
                fprintf(dump, "\n");
            }
            flags[(e + 8) & 15]++;
            if (e > 0) checksum += x[0];
        }
        double dt = now_ns() - t0;
        if (dump) { fclose(dump); dump = NULL; }
        else if (dt < best) best = dt;
    }
    printf("daqp %s N=%d ns_per_state=%.1f", mode, N, N > 0 ? best / N : 0.0);
    for (int e = -8; e < 8; e++)
        if (flags[(e + 8) & 15]) printf(" exit%+d=%d", e, flags[(e + 8) & 15]);
    printf(" checksum=%.6g\n", checksum);
    return 0;
}
