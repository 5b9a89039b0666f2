/*
 * The quadctl C API flying a toy quadrotor: the paper's output-feedback law and the three
 * baselines, in float and in double, each at 500 Hz on a rigid body integrated here at 10 kHz
 * (attitude (1) without damping or disturbance, altitude m z'' = u cos(theta)cos(phi) - m g).
 * The output-feedback law is given the attitude and the altitude only; the baselines also the
 * rates.
 *
 * It prints, per run, every 250th tick's command and the final state as the bits of their
 * doubles, and an FNV-1a hash of every tick's command and state bits. A Rust twin of this file
 * (crates/quadctl-ffi/tests/c_example.rs) flies the same plant with quadctl-core's own types and
 * must print the same text: the test compiles this file with the system cc, links it against
 * libquadctl_ffi.a and compares.
 *
 *   cargo build --release -p quadctl-ffi
 *   cc -std=c11 -O2 -ffp-contract=off -I crates/quadctl-ffi/include examples/c/fly.c \
 *      target/release/libquadctl_ffi.a -lm -lpthread -ldl -o fly && ./fly
 *
 * -ffp-contract=off: no fused multiply-add, so that C and Rust round the same operations.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "quadctl.h"

static const double J[3] = {1.25, 1.25, 2.5}; /* kg m^2, the paper's vehicle (86) */
static const double MASS = 2.0;               /* kg */
static const double G = 9.81;                 /* m/s^2 */
static const double TICK = 2e-3;              /* s, 500 Hz */
static const int SUB = 20;                    /* plant steps per tick */
static const int TICKS = 2500;                /* 5 s */

typedef struct {
    double q[4], w[3], z, zdot;
} plant;

static uint64_t bits(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static void fnv(uint64_t *h, double x) {
    uint64_t b = bits(x);
    for (int i = 0; i < 8; i++) {
        *h ^= (b >> (8 * i)) & 0xff;
        *h *= 0x100000001b3ULL;
    }
}

/* One explicit Euler step of h: q' = B(q) w / 2 of (4), J w' = tau - w x J w, then |q| = 1. */
static void plant_step(plant *p, double u, const double tau[3], double h) {
    const double *q = p->q, *w = p->w;
    double jw[3] = {J[0] * w[0], J[1] * w[1], J[2] * w[2]};
    double c[3] = {w[1] * jw[2] - w[2] * jw[1], w[2] * jw[0] - w[0] * jw[2],
                   w[0] * jw[1] - w[1] * jw[0]};
    double wdot[3] = {(tau[0] - c[0]) / J[0], (tau[1] - c[1]) / J[1], (tau[2] - c[2]) / J[2]};
    double qvxw[3] = {q[2] * w[2] - q[3] * w[1], q[3] * w[0] - q[1] * w[2],
                      q[1] * w[1] - q[2] * w[0]};
    double qdot[4] = {-0.5 * (q[1] * w[0] + q[2] * w[1] + q[3] * w[2]),
                      0.5 * (q[0] * w[0] + qvxw[0]), 0.5 * (q[0] * w[1] + qvxw[1]),
                      0.5 * (q[0] * w[2] + qvxw[2])};
    double tilt = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
    double zddot = u * tilt / MASS - G;
    for (int i = 0; i < 4; i++) p->q[i] = q[i] + h * qdot[i];
    double n = sqrt(p->q[0] * p->q[0] + p->q[1] * p->q[1] + p->q[2] * p->q[2] + p->q[3] * p->q[3]);
    for (int i = 0; i < 4; i++) p->q[i] = p->q[i] / n;
    for (int i = 0; i < 3; i++) p->w[i] = w[i] + h * wdot[i];
    p->z = p->z + h * p->zdot;
    p->zdot = p->zdot + h * zddot;
}

static plant start(void) {
    /* About 39 degrees off level, 0.6 m below the first set point, at rest. */
    double q[4] = {0.9, 0.3, 0.25, 0.1};
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    plant p = {{q[0] / n, q[1] / n, q[2] / n, q[3] / n}, {0.0, 0.0, 0.0}, 0.4, 0.0};
    return p;
}

/* The reference: level at 1 m, then 1.5 m at 2 s, then a 0.2 rad pitch at 3 s. */
static void reference(int k, double q_d[4], double *z_d) {
    double n = sqrt(0.99 * 0.99 + 0.1 * 0.1);
    q_d[0] = 1.0, q_d[1] = 0.0, q_d[2] = 0.0, q_d[3] = 0.0;
    if (k >= 1500) q_d[0] = 0.99 / n, q_d[2] = 0.1 / n;
    *z_d = k >= 1000 ? 1.5 : 1.0;
}

static void report(const char *name, int k, const plant *p, uint64_t h) {
    printf("%s end tick %d q %016llx %016llx %016llx %016llx z %016llx hash %016llx\n", name, k,
           (unsigned long long)bits(p->q[0]), (unsigned long long)bits(p->q[1]),
           (unsigned long long)bits(p->q[2]), (unsigned long long)bits(p->q[3]),
           (unsigned long long)bits(p->z), (unsigned long long)h);
}

/* The same flight through either precision's API, written once as a macro over the suffix. */
#define FLY(SUFFIX, REAL)                                                                      \
    static int fly_##SUFFIX(const char *name, quadctl_controller_##SUFFIX *ctl, int rates) {  \
        plant p = start();                                                                     \
        uint64_t h = 0xcbf29ce484222325ULL;                                                    \
        for (int k = 0; k < TICKS; k++) {                                                      \
            double q_d[4], z_d;                                                                \
            reference(k, q_d, &z_d);                                                           \
            quadctl_output_##SUFFIX y = {{(REAL)p.q[0], (REAL)p.q[1], (REAL)p.q[2],            \
                                          (REAL)p.q[3]},                                       \
                                         (REAL)p.z};                                           \
            quadctl_rates_##SUFFIX w = {{(REAL)p.w[0], (REAL)p.w[1], (REAL)p.w[2]},            \
                                        (REAL)p.zdot};                                         \
            quadctl_reference_##SUFFIX r = {{(REAL)q_d[0], (REAL)q_d[1], (REAL)q_d[2],         \
                                             (REAL)q_d[3]},                                    \
                                            {0, 0, 0}, {0, 0, 0}, (REAL)z_d, 0, 0};            \
            quadctl_command_##SUFFIX cmd;                                                      \
            quadctl_status s = quadctl_step_##SUFFIX(ctl, &y, rates ? &w : NULL, &r,           \
                                                     (REAL)TICK, &cmd);                        \
            if (s != QUADCTL_OK) {                                                             \
                char msg[256];                                                                 \
                quadctl_error_message_##SUFFIX(ctl, msg, sizeof msg);                          \
                printf("%s tick %d: %s: %s\n", name, k, quadctl_status_name(s), msg);          \
                report(name, k, &p, h);                                                        \
                return 1;                                                                      \
            }                                                                                  \
            double u = cmd.thrust_n;                                                           \
            double tau[3] = {cmd.torque_nm[0], cmd.torque_nm[1], cmd.torque_nm[2]};            \
            fnv(&h, u);                                                                        \
            for (int i = 0; i < 3; i++) fnv(&h, tau[i]);                                       \
            if (k % 250 == 0)                                                                  \
                printf("%s tick %d u %016llx tau %016llx %016llx %016llx\n", name, k,          \
                       (unsigned long long)bits(u), (unsigned long long)bits(tau[0]),          \
                       (unsigned long long)bits(tau[1]), (unsigned long long)bits(tau[2]));    \
            for (int i = 0; i < SUB; i++) plant_step(&p, u, tau, TICK / SUB);                  \
            for (int i = 0; i < 4; i++) fnv(&h, p.q[i]);                                       \
            fnv(&h, p.z);                                                                      \
        }                                                                                      \
        report(name, TICKS, &p, h);                                                            \
        return 0;                                                                              \
    }

FLY(f32, float)
FLY(f64, double)

/* A failed call prints its status and message and ends the program with status 2. */
#define CHECK(call)                                                                            \
    do {                                                                                       \
        quadctl_status s_ = (call);                                                            \
        if (s_ != QUADCTL_OK) {                                                                \
            fprintf(stderr, "%s: %s\n", #call, quadctl_status_name(s_));                       \
            return 2;                                                                          \
        }                                                                                      \
    } while (0)

int main(void) {
    static quadctl_controller_f32 c32; /* the caller's storage: no heap anywhere */
    static quadctl_controller_f64 c64;
    const float j32[3] = {1.25f, 1.25f, 2.5f};
    const double j64[3] = {1.25, 1.25, 2.5};

    /* The paper's law with the realistic preset's gains: K1 = 1, k1z = 9, m g feed-forward. */
    quadctl_xian2015_params_f32 x32;
    CHECK(quadctl_xian2015_params_paper_f32(&x32));
    x32.k1[0] = x32.k1[1] = x32.k1[2] = 1.0f;
    x32.k1z_n = 9.0f;
    x32.gravity_ff_n = (float)(MASS * G);
    x32.attitude_filter_init = QUADCTL_FILTER_INIT_RF_ZERO;
    quadctl_xian2015_params_f64 x64;
    CHECK(quadctl_xian2015_params_paper_f64(&x64));
    x64.k1[0] = x64.k1[1] = x64.k1[2] = 1.0;
    x64.k1z_n = 9.0;
    x64.gravity_ff_n = MASS * G;
    x64.attitude_filter_init = QUADCTL_FILTER_INIT_RF_ZERO;

    int failed = 0;
    CHECK(quadctl_init_xian2015_f32(&c32, &x32));
    failed += fly_f32("xian2015-f32", &c32, 0);
    CHECK(quadctl_init_xian2015_f64(&c64, &x64));
    failed += fly_f64("xian2015-f64", &c64, 0);

    quadctl_pd_params_f32 pd32;
    CHECK(quadctl_pd_params_placed_f32((float)MASS, j32, &pd32));
    CHECK(quadctl_init_pd_f32(&c32, &pd32));
    failed += fly_f32("pd-f32", &c32, 1);
    quadctl_pd_params_f64 pd64;
    CHECK(quadctl_pd_params_placed_f64(MASS, j64, &pd64));
    CHECK(quadctl_init_pd_f64(&c64, &pd64));
    failed += fly_f64("pd-f64", &c64, 1);

    quadctl_so3_params_f32 so32;
    CHECK(quadctl_so3_params_placed_f32((float)MASS, j32, &so32));
    CHECK(quadctl_init_so3_f32(&c32, &so32));
    failed += fly_f32("so3-f32", &c32, 1);
    quadctl_so3_params_f64 so64;
    CHECK(quadctl_so3_params_placed_f64(MASS, j64, &so64));
    CHECK(quadctl_init_so3_f64(&c64, &so64));
    failed += fly_f64("so3-f64", &c64, 1);

    quadctl_rise_params_f32 ri32;
    CHECK(quadctl_rise_params_placed_f32((float)MASS, j32, &ri32));
    CHECK(quadctl_init_rise_f32(&c32, &ri32));
    failed += fly_f32("rise-f32", &c32, 1);
    quadctl_rise_params_f64 ri64;
    CHECK(quadctl_rise_params_placed_f64(MASS, j64, &ri64));
    CHECK(quadctl_init_rise_f64(&c64, &ri64));
    failed += fly_f64("rise-f64", &c64, 1);

    /* The output-feedback law refuses rates: it measures no velocity. */
    CHECK(quadctl_init_xian2015_f32(&c32, &x32));
    quadctl_output_f32 y = {{1, 0, 0, 0}, 0};
    quadctl_rates_f32 w = {{0, 0, 0}, 0};
    quadctl_reference_f32 r = {{1, 0, 0, 0}, {0, 0, 0}, {0, 0, 0}, 0, 0, 0};
    quadctl_command_f32 cmd;
    quadctl_status s = quadctl_step_f32(&c32, &y, &w, &r, 2e-3f, &cmd);
    char msg[160];
    quadctl_error_message_f32(&c32, msg, sizeof msg);
    printf("xian2015 given rates: %s: %s\n", quadctl_status_name(s), msg);
    return failed ? 1 : 0;
}
