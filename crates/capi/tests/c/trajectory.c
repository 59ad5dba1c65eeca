/* C99. omnimpc_controller_set_trajectory: a valid trajectory is taken, a
 * NULL array, a length beyond the horizon and a NaN are refused with their
 * status codes and the reference is kept; the controller steps with it.
 * Prints `name status` lines; tests/c_example.rs checks them. */
#include <math.h>
#include <stdio.h>

#include "omnimpc.h"

#define N 16

int main(void) {
    OmnimpcController *ctl = omnimpc_controller_new(NULL, NULL);
    if (ctl == NULL) {
        return 1;
    }
    double vx[N + 1], vy[N + 1], wz[N + 1], x[N + 1], y[N + 1];
    for (int k = 0; k <= N; k++) {
        vx[k] = k < 8 ? 0.3 : 0.0; /* a stop announced 0.9 s ahead */
        vy[k] = 0.0;
        wz[k] = 0.2;
        x[k] = 0.03 * k;
        y[k] = 0.0;
    }
    printf("valid %s\n", omnimpc_status_name(
        omnimpc_controller_set_trajectory(ctl, vx, vy, wz, NULL, NULL, N)));
    printf("short %s\n", omnimpc_status_name(
        omnimpc_controller_set_trajectory(ctl, vx, vy, wz, NULL, NULL, 3)));
    printf("positions %s\n", omnimpc_status_name(
        omnimpc_controller_set_trajectory(ctl, vx, vy, wz, x, y, N)));
    printf("too_long %s\n", omnimpc_status_name(
        omnimpc_controller_set_trajectory(ctl, vx, vy, wz, NULL, NULL, N + 1)));
    printf("too_long_error %s\n", omnimpc_last_error(ctl));
    printf("empty %s\n", omnimpc_status_name(
        omnimpc_controller_set_trajectory(ctl, vx, vy, wz, NULL, NULL, 0)));
    printf("null %s\n", omnimpc_status_name(
        omnimpc_controller_set_trajectory(ctl, vx, NULL, wz, NULL, NULL, N)));
    printf("one_position %s\n", omnimpc_status_name(
        omnimpc_controller_set_trajectory(ctl, vx, vy, wz, x, NULL, N)));
    wz[5] = NAN;
    printf("nan %s\n", omnimpc_status_name(
        omnimpc_controller_set_trajectory(ctl, vx, vy, wz, NULL, NULL, N)));
    printf("nan_error %s\n", omnimpc_last_error(ctl));
    OmnimpcSensors in = {0};
    OmnimpcCommands out;
    int finite = 1;
    for (int k = 1; k <= 50; k++) {
        in.timestamp_ns = (uint64_t)k * 10000000u;
        in.imu_accelerometer_m_s2[2] = 9.81;
        if (omnimpc_controller_step(ctl, &in, &out) != OMNIMPC_STATUS_OK) {
            finite = 0;
        }
        for (int w = 0; w < 3; w++) {
            finite &= isfinite(out.wheel_speed_targets_rad_s[w]);
        }
    }
    printf("steps %s\n", finite ? "finite" : "failed");
    omnimpc_controller_free(ctl);
    return 0;
}
