/*
 * The vdrone cascade from C through vd-ffi (vdrone.h + the static library libvd_ffi.a).
 *
 * Runs the scripted closed-loop sequence of embedded/cortex-m7/src/lib.rs: 1100 rotational
 * ticks (500 Hz) with a translational tick (100 Hz) before every fifth, on a toy rigid body with a
 * 10 % lift loss, then a 0.2 s aggressive phase (far reference, disturbance torque). Prints every
 * output as the hex bit pattern of its float, in the same lines as the Rust run
 * (`cargo run --release --manifest-path embedded/cortex-m7/Cargo.toml --example host_replay`), so
 * that scripts/check_firmware.py can compare them bit for bit. The toy plant below performs the
 * same IEEE-754 float operations in the same order as `Plant::step` in Rust; compile without
 * floating-point contraction (-ffp-contract=off) so that the compiler does not fuse them.
 *
 *   cargo build --release -p vd-ffi
 *   cc -std=c99 -O2 -ffp-contract=off -Icrates/vd-ffi/include examples/c/cascade.c \
 *      target/release/libvd_ffi.a -lm -lpthread -ldl -o cascade && ./cascade
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "vdrone.h"

enum { NOMINAL_TICKS = 1000, AGGRESSIVE_TICKS = 100, ROTATIONAL_TICKS = 1100 };
static const float DT_ROTATIONAL = 0.002f;   /* s */
static const float DT_TRANSLATIONAL = 0.01f; /* s */
static const float LIFT_FACTOR = 0.9f;       /* the plant gets 90 % of the allocated thrust */

/* the toy plant: NED earth frame, FRD body frame, SI units */
typedef struct {
    float p[3], v[3];
    float q[4]; /* w, x, y, z: body -> earth */
    float w[3];
} Plant;

static void plant_step(Plant *s, float f, const float tau[3], float m, float g, const float j[3],
                       float dt) {
    float qw = s->q[0], qx = s->q[1], qy = s->q[2], qz = s->q[3];
    float wx = s->w[0], wy = s->w[1], wz = s->w[2];
    float ax = 2.0f * (qx * qz + qw * qy);
    float ay = 2.0f * (qy * qz - qw * qx);
    float az = 1.0f - 2.0f * (qx * qx + qy * qy);
    float sc = LIFT_FACTOR * f / m;
    float acc[3] = {-ax * sc, -ay * sc, -az * sc + g};
    float hx = j[0] * wx, hy = j[1] * wy, hz = j[2] * wz;
    float dwx = (tau[0] - (wy * hz - wz * hy)) / j[0];
    float dwy = (tau[1] - (wz * hx - wx * hz)) / j[1];
    float dwz = (tau[2] - (wx * hy - wy * hx)) / j[2];
    float dqw = -0.5f * (qx * wx + qy * wy + qz * wz);
    float dqx = 0.5f * (qw * wx + qy * wz - qz * wy);
    float dqy = 0.5f * (qw * wy - qx * wz + qz * wx);
    float dqz = 0.5f * (qw * wz + qx * wy - qy * wx);
    for (int i = 0; i < 3; i++) {
        s->p[i] += s->v[i] * dt;
        s->v[i] += acc[i] * dt;
    }
    float nw = qw + dqw * dt, nx = qx + dqx * dt, ny = qy + dqy * dt, nz = qz + dqz * dt;
    float n = sqrtf(nw * nw + nx * nx + ny * ny + nz * nz);
    s->q[0] = nw / n;
    s->q[1] = nx / n;
    s->q[2] = ny / n;
    s->q[3] = nz / n;
    s->w[0] = wx + dwx * dt;
    s->w[1] = wy + dwy * dt;
    s->w[2] = wz + dwz * dt;
}

static void hex(float x) {
    unsigned int bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %08x", bits);
}

static void hex3(const VdVec3 *v) {
    hex(v->x);
    hex(v->y);
    hex(v->z);
}

static VdVec3 vec3(const float a[3]) {
    VdVec3 v = {a[0], a[1], a[2]};
    return v;
}

static int report(const char *what, const VdError *e) {
    char msg[128];
    vd_error_message(e, msg, sizeof msg);
    fprintf(stderr, "error: %s: %s\n", what, msg);
    return 1;
}

int main(void) {
    VdCascadeParams params;
    VdError err;
    static VdCascade cascade; /* 2304 bytes, no heap */
    if (vd_cascade_params_default(&params) != VD_STATUS_OK) return 1;
    params.force_observer = VD_FORCE_OBSERVER_VDO; /* the corrected VDO; the SMO is on */
    if (vd_cascade_init(&cascade, &params, &err) != VD_STATUS_OK) return report("init", &err);

    const float m = params.mass, g = params.gravity;
    const float j[3] = {params.inertia[0], params.inertia[4], params.inertia[8]};
    Plant plant = {{0.3f, -0.2f, -1.8f}, {0, 0, 0}, {1, 0, 0, 0}, {0, 0, 0}};
    float f = m * g, tau[3] = {0, 0, 0};

    for (int k = 0; k < ROTATIONAL_TICKS; k++) {
        VdVehicleState state;
        state.position = vec3(plant.p);
        state.velocity = vec3(plant.v);
        state.attitude.w = plant.q[0];
        state.attitude.x = plant.q[1];
        state.attitude.y = plant.q[2];
        state.attitude.z = plant.q[3];
        state.body_rate = vec3(plant.w);
        VdTrajectoryPoint ref;
        memset(&ref, 0, sizeof ref);
        float d[3] = {0, 0, 0};
        if (k < NOMINAL_TICKS) {
            ref.position.z = -2.0f;
            ref.yaw = 0.1f;
        } else {
            ref.position.x = 25.0f;
            ref.position.y = -25.0f;
            ref.position.z = -12.0f;
            ref.velocity.x = 3.0f;
            ref.velocity.y = -3.0f;
            ref.yaw = 2.5f;
            d[0] = 0.8f;
            d[1] = -0.6f;
            d[2] = 0.3f;
        }
        if (k % 5 == 0) {
            VdTranslationalOutput t;
            VdStatus s = vd_cascade_translational_tick(&cascade, &ref, &state, DT_TRANSLATIONAL,
                                                       &t, &err);
            printf("T %04d", k);
            if (s == VD_STATUS_OK) {
                hex(t.thrust);
                hex(t.lift_loss);
                hex(t.applied_thrust);
                hex3(&t.euler_setpoint);
                hex3(&t.body_rate_setpoint);
            } else {
                printf(" error %u", (unsigned)s);
            }
            printf("\n");
        }
        VdRotationalOutput r;
        VdStatus s = vd_cascade_rotational_tick(&cascade, &state.attitude, &state.body_rate,
                                                DT_ROTATIONAL, &r, &err);
        printf("R %04d", k);
        if (s == VD_STATUS_OK) {
            for (int i = 0; i < 8; i++) hex(r.commands[i]);
            hex(r.collective);
            hex3(&r.torque);
            hex3(&r.torque_disturbance);
            printf(" %u", (unsigned)r.saturation);
            f = r.collective;
            tau[0] = r.torque.x;
            tau[1] = r.torque.y;
            tau[2] = r.torque.z;
        } else {
            printf(" error %u", (unsigned)s);
        }
        printf("\n");
        float torque[3] = {tau[0] + d[0], tau[1] + d[1], tau[2] + d[2]};
        plant_step(&plant, f, torque, m, g, j, DT_ROTATIONAL);
    }

    /* the typed errors: a null pointer and a bad parameter are reported, never undefined */
    VdRotationalOutput r;
    VdStatus s = vd_cascade_rotational_tick(&cascade, NULL, NULL, DT_ROTATIONAL, &r, &err);
    fprintf(stderr, "null attitude: %s\n", vd_status_name(s));
    params.smo_l1 = -1.0f;
    s = vd_cascade_init(&cascade, &params, &err);
    char msg[128];
    vd_error_message(&err, msg, sizeof msg);
    fprintf(stderr, "smo_l1 = -1: %s (%s)\n", vd_status_name(s), msg);
    return 0;
}
