// The telemetry datagram, schema v1 (README "Telemetry"): one JSON object per processed frame
// with the tracker's state, the pose and, when a goal is set, the pose error as the display
// shows it. Plain structs in, text out; nothing here knows about sockets or the pipeline.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace teleaid::telemetry {

inline constexpr int kSchemaVersion = 1;
// Every datagram fits in this (one Ethernet frame with room for IPv6 and tunnel headers).
inline constexpr std::size_t kMaxDatagramBytes = 1400;

// The motion to make, in the tool frame, as the display shows it (mm and degrees).
struct ErrorReport {
    double x_mm = 0.0, y_mm = 0.0, z_mm = 0.0;
    double pitch_deg = 0.0, yaw_deg = 0.0, roll_deg = 0.0;
};

// One processed frame as the per-frame log and the datagram both carry it.
struct FrameReport {
    std::uint64_t frame = 0;      // index of the frame in this run (the log's "frame")
    std::uint64_t sequence = 0;   // the source's frame counter
    std::int64_t capture_ns = 0;  // CLOCK_MONOTONIC
    std::string_view state;       // "not_tracking", "acquire", "track"
    bool found = false;
    bool degraded = false;
    std::array<double, 16> T_camera_target{};  // row-major, mm; only when found
    bool has_goal = false;
    std::string_view goal;   // its name
    bool has_error = false;  // found and a goal
    ErrorReport error;
    bool within_tolerance = false;
};

// Filled in at the moment of sending.
struct SendStamp {
    std::uint64_t seq = 0;              // datagram counter: a gap at the receiver is loss
    std::int64_t sent_ns = 0;           // CLOCK_MONOTONIC, the clock capture_ns is on
    std::int64_t sent_realtime_ns = 0;  // CLOCK_REALTIME, for a controller on another clock
};

class JsonWriter;
// The six error members ("x_mm" ... "roll_deg"), into the object `w` is writing: the datagram's
// "error" and the per-frame log's write them with this, so both carry the same digits.
void write_error_members(JsonWriter& w, const ErrorReport& e);

// Writes the datagram into `out`; returns its size, or 0 if it does not fit (it always fits
// kMaxDatagramBytes).
std::size_t encode_datagram(const FrameReport& report, const SendStamp& stamp, std::span<char> out);

}  // namespace teleaid::telemetry
