/* The speed of this machine in the core benchmark's unit: nanoseconds per step of rk4.c's loop
 * (the plausible set, 1 ms steps, every output per step), timed without Rust or cargo, so that
 * a benchmark of whole programs (scripts/bench_diagnosis.py) can state its runtimes relative to
 * the machine it ran on. Prints the median over interleaved rounds, then the fastest and slowest.
 *
 *     cc -O3 -march=x86-64 time_loop.c -lm -o time_loop && ./time_loop
 *
 * rk4.c is included, not declared again, so its types and functions have one definition. Not
 * part of the qcar-cref crate (its build compiles rk4.c only). */
#include "rk4.c"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define STEPS 1024
#define CALLS 100
#define ROUNDS 41

static int by_value(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The root of f(x) = a x + b x^2 + c x^3 - w near w / a (Newton; the forces are monotonic). */
static double root(double a, double b, double c, double w) {
    double x = w / a;
    for (int i = 0; i < 50; i++) x -= (((c * x + b) * x + a) * x - w) / ((3.0 * c * x + 2.0 * b) * x + a);
    return x;
}

int main(void) {
    /* model.md's plausible set; the static equilibrium as the Rust core solves it. */
    qcar_params p = {27.5, 250.0, 50000.0, 10000.0, 150000.0, 1000000.0, 0.0, 0.0, 1200.0,
                     3000.0, -300.0, 1.0, 0.1, 0.01, 1.0, 1.0, 1.0, 9.81, 0.0, 0.0};
    p.s0 = root(p.k1 * p.c1, 0.0, p.k1 * p.c2, p.m2 * p.g);
    p.d0 = root(p.k3 * p.c3, p.k3 * p.c4, p.k3 * p.c5, (p.m1 + p.m2) * p.g);
    static double road[STEPS + 1], out[12 * (STEPS + 1)], per_step[ROUNDS];
    /* The core benchmark's road (benches/core.rs). */
    for (int k = 0; k <= STEPS; k++) road[k] = 0.01 * sin(k * 0.0137) * cos(k * 0.0031);
    double sink = 0.0;
    for (int r = 0; r < ROUNDS; r++) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (int c = 0; c < CALLS; c++) {
            qcar_prepared prepared;
            qcar_c_prepare(&p, &prepared);
            double x[4] = {road[0], 0.0, road[0], 0.0};
            qcar_c_simulate(&prepared, x, road, STEPS + 1, 1e-3, out);
            sink += out[12 * STEPS];
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double ns = (t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec);
        per_step[r] = ns / ((double)CALLS * STEPS);
    }
    qsort(per_step, ROUNDS, sizeof(double), by_value);
    if (!isfinite(sink)) {
        fprintf(stderr, "time_loop: the simulation diverged\n");
        return 1;
    }
    printf("%.1f %.1f %.1f\n", per_step[ROUNDS / 2], per_step[0], per_step[ROUNDS - 1]);
    return 0;
}
