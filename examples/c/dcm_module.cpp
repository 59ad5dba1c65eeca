// omnimpc in a NAOqi DCM module, the shape of docs/capi.md "Integrating into
// NAOqi's DCM": the step runs in the DCM's pre-process callback, the status is
// handled per cycle, the post-process callback copies it to a log ring.
// The NAOqi calls (ALMemory fast access, the DCM's actuator alias, the
// callback connection) are replaced by stubs: a simulated DCM with a jittered
// cycle (11-13 ms), the commanded wheel speeds and joints fed back as the
// measurements. Built and run by crates/capi/tests/c_example.rs (C++11).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "omnimpc.h"

namespace {

// --- stubs for what the module gets from NAOqi's SDK ----------------------
struct FakeDcm {
    std::uint64_t time_ns = 0;
    unsigned cycle = 0;
    double wheels[3] = {0.0, 0.0, 0.0};
    double joints[3] = {0.0, 0.0, 0.0};
    // The cycle arrives every 11-13 ms in practice.
    void advance() {
        static const std::uint64_t jitter_ms[4] = {11, 13, 12, 11};
        time_ns += jitter_ms[cycle % 4] * 1000000ULL;
        ++cycle;
    }
};

// A fixed-size ring of statuses, filled on the DCM thread without allocating.
struct StatusRing {
    OmnimpcStatus entries[64];
    unsigned next = 0;
    void push(OmnimpcStatus s) { entries[next++ % 64] = s; }
};

}  // namespace

class OmnimpcBalance {
  public:
    // At module start-up (allocates): check the header, create the handle.
    bool init(const char *config_toml) {
        if (!omnimpc_abi_compatible(OMNIMPC_ABI_VERSION, sizeof(OmnimpcSensors), sizeof(OmnimpcCommands),
                                    sizeof(OmnimpcDiagnostics))) {
            std::fprintf(stderr, "omnimpc: %s\n", omnimpc_last_global_error());
            return false;
        }
        if (omnimpc_controller_create(config_toml, nullptr, &ctl_) != OMNIMPC_STATUS_OK) {
            std::fprintf(stderr, "omnimpc: %s\n", omnimpc_last_global_error());
            return false;
        }
        return omnimpc_controller_set_velocity(ctl_, 0.2, 0.0, 0.0) == OMNIMPC_STATUS_OK;
    }
    ~OmnimpcBalance() { omnimpc_controller_free(ctl_); }
    OmnimpcBalance() = default;
    OmnimpcBalance(const OmnimpcBalance &) = delete;
    OmnimpcBalance &operator=(const OmnimpcBalance &) = delete;

    // The DCM's pre-process callback: no allocation, no lock, no I/O.
    void onPreProcess(FakeDcm &dcm) {
        OmnimpcSensors in;
        std::memset(&in, 0, sizeof in);
        in.timestamp_ns = dcm.time_ns;  // the DCM's time of this cycle, not cycle * 10 ms
        for (int i = 0; i < 3; ++i) {
            in.wheel_speeds_rad_s[i] = dcm.wheels[i];
            in.leg_joint_positions_rad[i] = dcm.joints[i];
        }
        in.imu_accelerometer_m_s2[2] = 9.81;
        OmnimpcCommands out;
        last_ = omnimpc_controller_step(ctl_, &in, &out);
        switch (last_) {
        case OMNIMPC_STATUS_OK:
        case OMNIMPC_STATUS_SENSOR_REJECTED:
        case OMNIMPC_STATUS_FRAME_REJECTED:
            write_actuators(dcm, out);  // finite: send them
            if (last_ != OMNIMPC_STATUS_OK) ++warnings_;
            break;
        default:
            write_actuators(dcm, out);  // emergency: wheels 0, legs held
            safe_state_ = true;         // drop stiffness / hand over; stop stepping
            break;
        }
    }

    // The DCM's post-process callback: record the status for a logging thread.
    void onPostProcess() { ring_.push(last_); }

    bool safe_state() const { return safe_state_; }
    unsigned warnings() const { return warnings_; }
    OmnimpcController *handle() { return ctl_; }

  private:
    static void write_actuators(FakeDcm &dcm, const OmnimpcCommands &out) {
        for (int i = 0; i < 3; ++i) {
            dcm.wheels[i] = out.wheel_speed_targets_rad_s[i];
            dcm.joints[i] = out.leg_joint_targets_rad[i];
        }
    }

    OmnimpcController *ctl_ = nullptr;
    OmnimpcStatus last_ = OMNIMPC_STATUS_OK;
    StatusRing ring_;
    unsigned warnings_ = 0;
    bool safe_state_ = false;
};

int main() {
    OmnimpcBalance module;
    if (!module.init(nullptr)) return 1;
    FakeDcm dcm;
    const unsigned cycles = 800;
    for (unsigned k = 0; k < cycles && !module.safe_state(); ++k) {
        dcm.advance();
        module.onPreProcess(dcm);
        module.onPostProcess();
    }
    OmnimpcDiagnostics d;
    if (omnimpc_controller_diagnostics(module.handle(), &d) != OMNIMPC_STATUS_OK) return 1;
    std::printf("dcm module: %u jittered cycles, %u warnings, fallback %d, vx %.2f m/s\n", dcm.cycle,
                module.warnings(), static_cast<int>(d.fallback), d.commanded_vx_m_s);
    return module.safe_state() ? 1 : 0;
}
