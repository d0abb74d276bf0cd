/* Tessera's generated C on the benchmark states, timed exactly as the peers' harnesses time
 * theirs (upop_bench.cpp, daqp_bench.c): one loop over the first N states with clock_gettime
 * around it, the best ns per state over REPS passes. Built by eval_compare.sh with
 *   gcc -std=c99 -O2 -DCTRL_H='"generated/NAME.h"' -DCTRL_EVALUATE=NAME_evaluate \
 *       -DCTRL_NTHETA=.. -DCTRL_NU=.. tessera_bench.c generated/NAME.c
 * (the same -O2 as PPOPT's C++), so that the ratios compare code, not harnesses: the divan
 * numbers of `cargo bench -p tessera-tests --bench evaluate` go through Rust's FFI and report
 * a median, not a best pass.
 *
 *   tessera_bench STATES.txt N REPS
 *
 * Prints the best ns per state and how many states returned ok (status 0). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include CTRL_H

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e9 + t.tv_nsec;
}

int main(int argc, char **argv)
{
    FILE *sf;
    int count, nt, n, reps, r, k, located = 0;
    double *st, best = 1e300, u[CTRL_NU];
    volatile double sink = 0;
    if (argc != 4) {
        fprintf(stderr, "usage: tessera_bench STATES N REPS\n");
        return 2;
    }
    sf = fopen(argv[1], "r");
    if (!sf || fscanf(sf, "%d %d", &count, &nt) != 2 || nt != CTRL_NTHETA) {
        fprintf(stderr, "bad states file %s\n", argv[1]);
        return 2;
    }
    st = malloc(sizeof(double) * (size_t)count * (size_t)nt + 1);
    for (k = 0; k < count * nt; k++) {
        if (fscanf(sf, "%lf", &st[k]) != 1) {
            fprintf(stderr, "short states file\n");
            return 2;
        }
    }
    n = atoi(argv[2]);
    if (n > count) {
        n = count;
    }
    reps = atoi(argv[3]);
    for (r = 0; r < reps; r++) {
        double t0 = now_ns(), dt;
        located = 0;
        for (k = 0; k < n; k++) {
            if (CTRL_EVALUATE(&st[(size_t)k * (size_t)nt], u) == 0) {
                located++;
                sink = sink + u[0];
            }
        }
        dt = now_ns() - t0;
        if (dt < best) {
            best = dt;
        }
    }
    printf("tessera N=%d ns_per_state=%.1f located=%d\n", n, n > 0 ? best / n : 0.0, located);
    return 0;
}
