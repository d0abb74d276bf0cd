// PPOPT's generated C++ point location (uPOP, `generate_code_cpp(solution, "double")`) on the
// benchmark states. Built by eval_compare.sh with
//   g++ -std=c++17 -O2 -include limits -DUPOP_HPP='"upop.hpp"' upop_bench.cpp
// (`-include limits`: the generated header uses std::numeric_limits without including it).
//
//   upop_bench STATES.txt N MODE REPS
// MODE: public     UPOP::point_location + UPOP::evaluate_region, the exported interface (in
//                  PPOPT 1.6.12's template, point_location calls locate_with_overlap for a
//                  non-overlapping solution: its test of solution_overlap is inverted, so it
//                  scans every region and compares objectives);
//       nooverlap  UPOP::locate_no_overlap + UPOP::evaluate_region (first region that contains
//                  theta, what point_location presumably meant for this solution).
// evaluate_region writes all x_dim = nz entries of z (PPOPT's solution is the whole z, not u).
// Prints the best ns per state over REPS passes and how many states were located. With
// UPOP_BENCH_DUMP=FILE, an extra untimed pass writes `1 z_1 ... z_nu` (located) or `-1` per state.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>
#include UPOP_HPP

static double now_ns() {
    timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e9 + t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 5) { std::fprintf(stderr, "usage: upop_bench STATES N public|nooverlap REPS\n"); return 2; }
    FILE *sf = std::fopen(argv[1], "r");
    if (!sf) { std::perror("open"); return 2; }
    int count, nt;
    if (std::fscanf(sf, "%d %d", &count, &nt) != 2 || nt != UPOP::theta_dim) { std::fprintf(stderr, "bad states\n"); return 2; }
    std::vector<UPOP::float_> st((size_t)count * nt);
    for (auto &x : st) { double v; if (std::fscanf(sf, "%lf", &v) != 1) return 2; x = v; }
    int N = std::atoi(argv[2]);
    if (N > count) N = count;
    bool pub = std::strcmp(argv[3], "public") == 0;
    int reps = std::atoi(argv[4]);
    double best = 1e300;
    int located = 0;
    UPOP::float_ out[UPOP::x_dim];
    volatile double sink = 0;
    const char *dump_path = std::getenv("UPOP_BENCH_DUMP");
    int nu = std::getenv("UPOP_BENCH_NU") ? std::atoi(std::getenv("UPOP_BENCH_NU")) : 1;
    FILE *dump = nullptr;
    for (int r = 0; r < reps + (dump_path != nullptr); r++) {
        located = 0;
        if (r == reps) dump = std::fopen(dump_path, "w");
        double t0 = now_ns();
        for (int k = 0; k < N; k++) {
            UPOP::float_ *th = &st[(size_t)k * nt];
            int id = pub ? UPOP::point_location(th) : UPOP::locate_no_overlap(th);
            if (id != NOT_IN_FEASIBLE_SPACE) {
                UPOP::evaluate_region(id, th, out);
                located++;
                sink = sink + out[0];
                if (dump) {
                    std::fprintf(dump, "1");
                    for (int i = 0; i < nu && i < UPOP::x_dim; i++) std::fprintf(dump, " %.17g", (double)out[i]);
                    std::fprintf(dump, "\n");
                }
            } else if (dump) {
                std::fprintf(dump, "-1\n");
            }
        }
        double dt = now_ns() - t0;
        if (dump) { std::fclose(dump); dump = nullptr; }
        else if (dt < best) best = dt;
    }
    std::printf("upop %s N=%d ns_per_state=%.1f located=%d\n", argv[3], N, N > 0 ? best / N : 0.0, located);
    return 0;
}
