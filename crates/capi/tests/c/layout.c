/* C11. Prints the C compiler's view of the ABI structs (sizeof, alignof and
 * offsetof of every field) as `name value` lines; tests/c_example.rs compares
 * them with Rust's layout of the same types. */
#include <stddef.h>
#include <stdio.h>

#include "omnimpc.h"

#define SIZE(T) printf("sizeof %s %zu\n", #T, sizeof(T))
#define ALIGN(T) printf("alignof %s %zu\n", #T, (size_t)_Alignof(T))
#define OFFSET(T, f) printf("offsetof %s.%s %zu\n", #T, #f, offsetof(T, f))

int main(void) {
    SIZE(OmnimpcSensors);
    ALIGN(OmnimpcSensors);
    OFFSET(OmnimpcSensors, timestamp_ns);
    OFFSET(OmnimpcSensors, wheel_speeds_rad_s);
    OFFSET(OmnimpcSensors, leg_joint_positions_rad);
    OFFSET(OmnimpcSensors, imu_accelerometer_m_s2);
    OFFSET(OmnimpcSensors, imu_gyroscope_rad_s);

    SIZE(OmnimpcCommands);
    ALIGN(OmnimpcCommands);
    OFFSET(OmnimpcCommands, timestamp_ns);
    OFFSET(OmnimpcCommands, wheel_speed_targets_rad_s);
    OFFSET(OmnimpcCommands, leg_joint_targets_rad);

    SIZE(OmnimpcDiagnostics);
    ALIGN(OmnimpcDiagnostics);
    OFFSET(OmnimpcDiagnostics, timestamp_ns);
    OFFSET(OmnimpcDiagnostics, tilt_angle_rad);
    OFFSET(OmnimpcDiagnostics, slope_rad);
    OFFSET(OmnimpcDiagnostics, slope_heading_rad);
    OFFSET(OmnimpcDiagnostics, cop_x_m);
    OFFSET(OmnimpcDiagnostics, cop_y_m);
    OFFSET(OmnimpcDiagnostics, min_planned_cop_margin_m);
    OFFSET(OmnimpcDiagnostics, max_slack);
    OFFSET(OmnimpcDiagnostics, qp_time_us);
    OFFSET(OmnimpcDiagnostics, base_velocity_x_m_s);
    OFFSET(OmnimpcDiagnostics, base_velocity_y_m_s);
    OFFSET(OmnimpcDiagnostics, yaw_rad);
    OFFSET(OmnimpcDiagnostics, commanded_vx_m_s);
    OFFSET(OmnimpcDiagnostics, commanded_vy_m_s);
    OFFSET(OmnimpcDiagnostics, commanded_wz_rad_s);
    OFFSET(OmnimpcDiagnostics, wheel_scale);
    OFFSET(OmnimpcDiagnostics, qp_iterations);
    OFFSET(OmnimpcDiagnostics, fallback_cycles);
    OFFSET(OmnimpcDiagnostics, mode);
    OFFSET(OmnimpcDiagnostics, fault);
    OFFSET(OmnimpcDiagnostics, fallback);
    OFFSET(OmnimpcDiagnostics, tilt_lifted_wheel);
    OFFSET(OmnimpcDiagnostics, frame_time);
    OFFSET(OmnimpcDiagnostics, rejected_frames);
    OFFSET(OmnimpcDiagnostics, sensor_rejected);
    OFFSET(OmnimpcDiagnostics, leg_ik_failed);
    OFFSET(OmnimpcDiagnostics, recovery_decision);

    SIZE(OmnimpcStatus);
    SIZE(OmnimpcMode);
    return 0;
}
