// SPDX-License-Identifier: MIT
// An in-process ConsoleBackend: the virtual rig on a white card and a simulated MCU behind the host link.
//
// For tests and for trying the console without hardware: configuration is a
// small validated key set saved as TOML, LED tests and uploads go to a
// SimMcu through McuLink over SimTransport, capture renders the virtual rig.
#pragma once

#include "console_backend.hpp"
#include "virtual_calibration_rig.hpp"

#include <mcu_link.hpp>
#include <host/rfc_sim.hpp>

#include <map>
#include <memory>
#include <mutex>

namespace rfcam::console {

class SimConsoleBackend final : public ConsoleBackend {
public:
    struct Options {
        sim::RingModel ring = sim::RingModel::regular(8);
        calib::WhiteTarget target;
        std::string config_path;      // `save` writes here
        std::string calibration_path; // `calibrate` writes here
        /// Wall time each calibration frame takes (a real camera's frame
        /// period); 0: as fast as the renderer.
        int frame_delay_ms = 0;
    };

    explicit SimConsoleBackend(Options options);
    ~SimConsoleBackend() override;
    /// Sets up the virtual rig and identifies the simulated MCU. Returns empty on success.
    std::string init();

    std::vector<std::string> status() override;
    std::vector<std::pair<std::string, std::uint64_t>> health() override;
    std::vector<std::string> config_keys() override;
    std::string config_get(const std::string& key, std::string& value) override;
    std::string config_set(const std::string& key, const std::string& value) override;
    std::string config_save(std::string& where) override;
    int led_count() override;
    std::string led_test(const LedTest& test) override;
    std::string capture_to_file(const std::string& path, std::string& info) override;
    std::string acquire_calibration_rig(calib::CalibrationRig*& rig) override;
    void release_calibration_rig() override;
    std::string calibration_path() override;
    std::string upload_calibration(const calib::CalibrationData& data, std::string& info) override;

    /// The simulated MCU (its stored patterns are what the upload sent).
    mcu::SimMcu& mcu() { return mcu_; }
    mculink::McuLink& link() { return *link_; }

private:
    class DelayedRig;
    Options options_;
    std::mutex mutex_;
    calib::VirtualCalibrationRig rig_;
    std::unique_ptr<DelayedRig> delayed_;
    mcu::SimMcu mcu_;
    std::unique_ptr<mculink::McuLink> link_;
    std::map<std::string, std::string> config_;
    bool rig_busy_ = false;
    std::string led_state_ = "off";
    std::uint64_t uploads_ = 0, captures_ = 0, saves_ = 0;
    std::string calibration_in_use_ = "none";
};

} // namespace rfcam::console
