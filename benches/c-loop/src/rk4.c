/* The quarter car's right-hand side and one classical RK4 step, written plainly in C as the
 * speed reference for the Rust core (same equations as model.md, base model, tanh mode 0). */
#include <math.h>

typedef struct {
    double m1, m2, c1, c2, c3, c4, c5, x1, x2, x3, x4, x5, x6, sigma_dz;
    double k1, k2, k3, g, s0, d0;
} qcar_params;

static void rhs(const qcar_params *p, const double x[4], double q, double out[4]) {
    double d = x[0] - x[2], s = p->s0 + d, sdot = x[1] - x[3];
    double fs = p->k1 * (p->c1 * s + p->c2 * s * s * s);
    double lin = sdot >= 0.0 ? p->x2 : p->x3;
    double fd = p->k2 * (p->x1 + lin * sdot + p->x4 * sdot * fabs(sdot))
                * (p->x5 + p->x6 * tanh(d / (3.0 * p->sigma_dz)));
    double D = p->d0 + q - x[0];
    double ft = p->k3 * (p->c3 * D + p->c4 * D * D + p->c5 * D * D * D);
    double fsusp = fs + fd;
    out[0] = x[1];
    out[1] = (ft - fsusp) / p->m1 - p->g;
    out[2] = x[3];
    out[3] = fsusp / p->m2 - p->g;
}

void qcar_c_rk4_step(const qcar_params *p, double x[4], double q, double dt) {
    double k1[4], k2[4], k3[4], k4[4], y[4];
    int i;
    rhs(p, x, q, k1);
    for (i = 0; i < 4; i++) y[i] = x[i] + 0.5 * dt * k1[i];
    rhs(p, y, q, k2);
    for (i = 0; i < 4; i++) y[i] = x[i] + 0.5 * dt * k2[i];
    rhs(p, y, q, k3);
    for (i = 0; i < 4; i++) y[i] = x[i] + dt * k3[i];
    rhs(p, y, q, k4);
    for (i = 0; i < 4; i++) x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

void qcar_c_simulate(const qcar_params *p, double x[4], const double *road, unsigned long n, double dt) {
    unsigned long k;
    for (k = 0; k < n; k++) qcar_c_rk4_step(p, x, road[k], dt);
}
