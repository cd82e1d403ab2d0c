/* The speed reference of the core benchmark: the quarter car's simulation loop written the way a C
 * programmer writes it when speed matters. Every constant the loop needs is computed once
 * (qcar_c_prepare: reciprocals of m1, M2 and 3 sigma_dz, degradation factors folded into the
 * coefficients, dt / 6), the right-hand side is inlined, pointers are restrict, and there is no
 * division in the loop.
 *
 * What it covers: model.md's base model as the Rust core's fast path runs it for the default
 * case (the plausible set, or any set with the optional physics off): spring (eq. 4), damper
 * (eq. 5) with its asymmetric linear term, quadratic term and exact tanh (damper.tanh_mode = 0),
 * tire (eq. 6), gravity; no friction, bump stop, lift-off, tire damping, correction or payload
 * beyond M2 = m2 + payload. The actuator is off (actuator_force = 0, actuator.lag = 0) and the top
 * mount rigid: the Rust core's fifth and sixth states stay constant then, so only the four
 * mechanical states are integrated here. Classical RK4, one step per road sample, the sample held
 * over the step; after each step the 12 outputs of model.md at the new state with the held road
 * sample (what the Rust core's simulate returns per row). */
#include <math.h>

typedef struct {
    double m1, m2, c1, c2, c3, c4, c5, x1, x2, x3, x4, x5, x6, sigma_dz;
    double k1, k2, k3, g, s0, d0;
} qcar_params;

typedef struct {
    double s0, d0, g;
    double spring1, spring3;          /* k1 c1, k1 c2 */
    double tire1, tire2, tire3;       /* k3 c3, k3 c4, k3 c5 */
    double damp0, damp_comp, damp_reb, damp_quad; /* x1, x2, x3, x4 */
    double shape0, shape1;            /* k2 x5, k2 x6 */
    double inv_m1, inv_m2, inv_3sigma;
} qcar_prepared;
/* lib.rs mirrors the size. */
_Static_assert(sizeof(qcar_prepared) == 17 * sizeof(double), "qcar_prepared is 17 doubles");

void qcar_c_prepare(const qcar_params *restrict p, qcar_prepared *restrict out) {
    out->s0 = p->s0;
    out->d0 = p->d0;
    out->g = p->g;
    out->spring1 = p->k1 * p->c1;
    out->spring3 = p->k1 * p->c2;
    out->tire1 = p->k3 * p->c3;
    out->tire2 = p->k3 * p->c4;
    out->tire3 = p->k3 * p->c5;
    out->damp0 = p->x1;
    out->damp_comp = p->x2;
    out->damp_reb = p->x3;
    out->damp_quad = p->x4;
    out->shape0 = p->k2 * p->x5;
    out->shape1 = p->k2 * p->x6;
    out->inv_m1 = 1.0 / p->m1;
    out->inv_m2 = 1.0 / p->m2;
    out->inv_3sigma = 1.0 / (3.0 * p->sigma_dz);
}

typedef struct {
    double spring, damper, tire, tire_compression, suspension, wheel_accel, body_accel;
} forces;

static inline __attribute__((always_inline)) forces
evaluate(const qcar_prepared *restrict p, double z1, double v1, double z2, double v2, double q) {
    forces f;
    double d = z1 - z2, s = p->s0 + d, sdot = v1 - v2;
    double lin = sdot >= 0.0 ? p->damp_comp : p->damp_reb;
    double shape = p->shape0 + p->shape1 * tanh(d * p->inv_3sigma);
    double D = p->d0 + q - z1;
    f.spring = (p->spring1 + p->spring3 * s * s) * s;
    f.damper = (p->damp0 + (lin + p->damp_quad * fabs(sdot)) * sdot) * shape;
    f.tire = ((p->tire3 * D + p->tire2) * D + p->tire1) * D;
    f.tire_compression = D;
    f.suspension = f.spring + f.damper;
    f.wheel_accel = (f.tire - f.suspension) * p->inv_m1 - p->g;
    f.body_accel = f.suspension * p->inv_m2 - p->g;
    return f;
}

static inline __attribute__((always_inline)) void
step(const qcar_prepared *restrict p, double *restrict x, double q, double dt, double half,
     double sixth) {
    double z1 = x[0], v1 = x[1], z2 = x[2], v2 = x[3];
    forces f1 = evaluate(p, z1, v1, z2, v2, q);
    double a1 = f1.wheel_accel, b1 = f1.body_accel;
    forces f2 = evaluate(p, z1 + half * v1, v1 + half * a1, z2 + half * v2, v2 + half * b1, q);
    double w2 = v1 + half * a1, u2 = v2 + half * b1, a2 = f2.wheel_accel, b2 = f2.body_accel;
    forces f3 = evaluate(p, z1 + half * w2, v1 + half * a2, z2 + half * u2, v2 + half * b2, q);
    double w3 = v1 + half * a2, u3 = v2 + half * b2, a3 = f3.wheel_accel, b3 = f3.body_accel;
    forces f4 = evaluate(p, z1 + dt * w3, v1 + dt * a3, z2 + dt * u3, v2 + dt * b3, q);
    double w4 = v1 + dt * a3, u4 = v2 + dt * b3, a4 = f4.wheel_accel, b4 = f4.body_accel;
    x[0] = z1 + sixth * (v1 + 2.0 * w2 + 2.0 * w3 + w4);
    x[1] = v1 + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    x[2] = z2 + sixth * (v2 + 2.0 * u2 + 2.0 * u3 + u4);
    x[3] = v2 + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
}

static inline __attribute__((always_inline)) void
outputs(const qcar_prepared *restrict p, const double *restrict x, double q, double *restrict y) {
    forces f = evaluate(p, x[0], x[1], x[2], x[3], q);
    y[0] = f.body_accel;
    y[1] = f.wheel_accel;
    y[2] = x[2];
    y[3] = x[0];
    y[4] = x[3];
    y[5] = x[1];
    y[6] = x[2] - x[0];
    y[7] = f.tire_compression;
    y[8] = f.spring;
    y[9] = f.damper;
    y[10] = f.tire;
    y[11] = f.suspension;
}

void qcar_c_rk4_step(const qcar_prepared *restrict p, double *restrict x, double q, double dt) {
    step(p, x, q, dt, 0.5 * dt, dt / 6.0);
}

/* `samples` road samples: row 0 of `out` holds the outputs at the initial state, row k + 1 those
 * after the step over sample k (held). `out` has 12 * samples values. */
void qcar_c_simulate(const qcar_prepared *restrict p, double *restrict x, const double *restrict road,
                     unsigned long samples, double dt, double *restrict out) {
    const double half = 0.5 * dt, sixth = dt / 6.0;
    unsigned long k;
    if (samples == 0) return;
    outputs(p, x, road[0], out);
    for (k = 0; k + 1 < samples; k++) {
        step(p, x, road[k], dt, half, sixth);
        outputs(p, x, road[k], out + 12 * (k + 1));
    }
}
