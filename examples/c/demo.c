/* omnimpc C example: a controller with the default (Pepper) configuration,
 * 1000 cycles of 10 ms in a crude closed loop (the commanded wheel speeds and
 * joint targets fed back as the measurements, the IMU reading a robot at rest),
 * then one deliberately bad frame to show the error path.
 * Build and run: see README.md in this folder. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "omnimpc.h"

#define CYCLES 1000
#define PERIOD_NS 10000000ULL

static int commands_finite(const OmnimpcCommands *c) {
    int i;
    for (i = 0; i < 3; ++i) {
        if (!isfinite(c->wheel_speed_targets_rad_s[i]) || !isfinite(c->leg_joint_targets_rad[i])) {
            return 0;
        }
    }
    return 1;
}

int main(void) {
    OmnimpcController *ctl;
    OmnimpcSensors in;
    OmnimpcCommands out;
    OmnimpcDiagnostics diag;
    OmnimpcStatus status;
    double max_wheel_rad_s = 0.0;
    int k, i;

    /* The header this file was compiled with must match the library. */
    if (!omnimpc_abi_compatible(OMNIMPC_ABI_VERSION, sizeof(OmnimpcSensors), sizeof(OmnimpcCommands),
                                sizeof(OmnimpcDiagnostics))) {
        fprintf(stderr, "%s (library ABI %u, header ABI %u)\n", omnimpc_last_global_error(),
                (unsigned)omnimpc_abi_version(), (unsigned)OMNIMPC_ABI_VERSION);
        return 1;
    }
    printf("omnimpc %s, ABI %u, sizeof sensors %zu commands %zu diagnostics %zu\n", omnimpc_version(),
           (unsigned)omnimpc_abi_version(), omnimpc_sizeof_sensors(), omnimpc_sizeof_commands(),
           omnimpc_sizeof_diagnostics());
    ctl = omnimpc_controller_new(NULL, NULL);
    if (ctl == NULL) {
        fprintf(stderr, "omnimpc_controller_new: %s\n", omnimpc_last_global_error());
        return 1;
    }
    status = omnimpc_controller_set_velocity(ctl, 0.2, 0.0, 0.0);
    if (status != OMNIMPC_STATUS_OK) {
        fprintf(stderr, "set_velocity: %s: %s\n", omnimpc_status_name(status), omnimpc_last_error(ctl));
        omnimpc_controller_free(ctl);
        return 1;
    }

    memset(&in, 0, sizeof in);
    memset(&out, 0, sizeof out);
    in.imu_accelerometer_m_s2[2] = 9.81;
    for (k = 1; k <= CYCLES; ++k) {
        in.timestamp_ns = (uint64_t)k * PERIOD_NS;
        status = omnimpc_controller_step(ctl, &in, &out);
        if (status != OMNIMPC_STATUS_OK) {
            fprintf(stderr, "cycle %d: %s: %s\n", k, omnimpc_status_name(status), omnimpc_last_error(ctl));
            omnimpc_controller_free(ctl);
            return 1;
        }
        if (!commands_finite(&out)) {
            fprintf(stderr, "cycle %d: non-finite command\n", k);
            omnimpc_controller_free(ctl);
            return 1;
        }
        for (i = 0; i < 3; ++i) {
            in.wheel_speeds_rad_s[i] = out.wheel_speed_targets_rad_s[i];
            in.leg_joint_positions_rad[i] = out.leg_joint_targets_rad[i];
            if (fabs(out.wheel_speed_targets_rad_s[i]) > max_wheel_rad_s) {
                max_wheel_rad_s = fabs(out.wheel_speed_targets_rad_s[i]);
            }
        }
    }
    status = omnimpc_controller_diagnostics(ctl, &diag);
    if (status != OMNIMPC_STATUS_OK) {
        fprintf(stderr, "diagnostics: %s: %s\n", omnimpc_status_name(status), omnimpc_last_error(ctl));
        omnimpc_controller_free(ctl);
        return 1;
    }
    printf("omnimpc demo: %d cycles of 10 ms, every status OMNIMPC_STATUS_OK, every command finite\n", CYCLES);
    printf("commanded twist: vx %.4f m/s, vy %.4f m/s, wz %.4f rad/s\n", diag.commanded_vx_m_s,
           diag.commanded_vy_m_s, diag.commanded_wz_rad_s);
    printf("wheel targets (FL FR B): %.4f %.4f %.4f rad/s, largest |target| %.4f rad/s\n",
           out.wheel_speed_targets_rad_s[OMNIMPC_WHEEL_FL], out.wheel_speed_targets_rad_s[OMNIMPC_WHEEL_FR],
           out.wheel_speed_targets_rad_s[OMNIMPC_WHEEL_B], max_wheel_rad_s);
    printf("leg targets (KneePitch HipPitch HipRoll): %.4f %.4f %.4f rad\n",
           out.leg_joint_targets_rad[OMNIMPC_KNEE_PITCH], out.leg_joint_targets_rad[OMNIMPC_HIP_PITCH],
           out.leg_joint_targets_rad[OMNIMPC_HIP_ROLL]);
    printf("mode %d, fault %d, fallback %d, CoP (%.4f, %.4f) m, tilt %.4f rad, slope %.4f rad\n", (int)diag.mode,
           (int)diag.fault, (int)diag.fallback, diag.cop_x_m, diag.cop_y_m, diag.tilt_angle_rad, diag.slope_rad);
    printf("last QP: %u iterations, %.1f us\n", (unsigned)diag.qp_iterations, diag.qp_time_us);

    /* One frame with a broken gyroscope: reported, and the commands stay usable. */
    in.timestamp_ns = (uint64_t)(CYCLES + 1) * PERIOD_NS;
    in.imu_gyroscope_rad_s[2] = NAN;
    status = omnimpc_controller_step(ctl, &in, &out);
    printf("bad frame: %s (%s), commands %s\n", omnimpc_status_name(status), omnimpc_last_error(ctl),
           commands_finite(&out) ? "finite" : "NOT FINITE");
    if (status != OMNIMPC_STATUS_SENSOR_REJECTED || !commands_finite(&out)) {
        omnimpc_controller_free(ctl);
        return 1;
    }
    in.imu_gyroscope_rad_s[2] = 0.0;

    /* A clock glitch (one frame 10 s ahead) is rejected; the next ordinary
     * frame is accepted. After the caller's own restart, reset: the next frame
     * starts afresh whatever its timestamp. */
    {
        OmnimpcStatus glitch, next, after_reset;
        in.timestamp_ns = (uint64_t)(CYCLES + 2) * PERIOD_NS + 10000000000ULL;
        glitch = omnimpc_controller_step(ctl, &in, &out);
        in.timestamp_ns = (uint64_t)(CYCLES + 3) * PERIOD_NS;
        next = omnimpc_controller_step(ctl, &in, &out);
        if (omnimpc_controller_reset(ctl) != OMNIMPC_STATUS_OK) {
            omnimpc_controller_free(ctl);
            return 1;
        }
        in.timestamp_ns = PERIOD_NS;
        after_reset = omnimpc_controller_step(ctl, &in, &out);
        printf("clock glitch: %s, then %s; after reset: %s\n", omnimpc_status_name(glitch), omnimpc_status_name(next),
               omnimpc_status_name(after_reset));
        if (!commands_finite(&out)) {
            omnimpc_controller_free(ctl);
            return 1;
        }
    }

    omnimpc_controller_free(ctl);
    return 0;
}
