// C++ use of the header, shaped like a DCM pre-process hook: checks that the
// header's extern "C" block links against the library from C++.
#include <cmath>
#include <cstdio>

#include "omnimpc.h"

namespace {

class BalanceHook {
  public:
    BalanceHook() : ctl_(omnimpc_controller_new(nullptr, nullptr)) {}
    ~BalanceHook() { omnimpc_controller_free(ctl_); }
    BalanceHook(const BalanceHook &) = delete;
    BalanceHook &operator=(const BalanceHook &) = delete;

    bool ok() const { return ctl_ != nullptr; }

    // Called once per DCM cycle with the values read from ALMemory.
    OmnimpcStatus onPreProcess(const OmnimpcSensors &sensors, OmnimpcCommands &commands) {
        return omnimpc_controller_step(ctl_, &sensors, &commands);
    }

    const char *lastError() const { return omnimpc_last_error(ctl_); }

  private:
    OmnimpcController *ctl_;
};

}  // namespace

int main() {
    BalanceHook hook;
    if (!hook.ok()) {
        std::fprintf(stderr, "new: %s\n", omnimpc_last_global_error());
        return 1;
    }
    OmnimpcSensors sensors{};
    sensors.imu_accelerometer_m_s2[2] = 9.81;
    OmnimpcCommands commands{};
    for (int k = 1; k <= 100; ++k) {
        sensors.timestamp_ns = static_cast<uint64_t>(k) * 12000000u;  // 12 ms, Pepper's reported DCM cycle
        OmnimpcStatus status = hook.onPreProcess(sensors, commands);
        if (status != OMNIMPC_STATUS_OK) {
            std::fprintf(stderr, "cycle %d: %s: %s\n", k, omnimpc_status_name(status), hook.lastError());
            return 1;
        }
        for (int i = 0; i < 3; ++i) {
            if (!std::isfinite(commands.wheel_speed_targets_rad_s[i]) || !std::isfinite(commands.leg_joint_targets_rad[i])) {
                std::fprintf(stderr, "cycle %d: non-finite command\n", k);
                return 1;
            }
            sensors.wheel_speeds_rad_s[i] = commands.wheel_speed_targets_rad_s[i];
            sensors.leg_joint_positions_rad[i] = commands.leg_joint_targets_rad[i];
        }
    }
    std::printf("c++ hook: 100 cycles OK\n");
    return 0;
}
