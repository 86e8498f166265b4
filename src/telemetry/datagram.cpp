#include "teleaid/telemetry/datagram.hpp"

#include "teleaid/telemetry/json_writer.hpp"

namespace teleaid::telemetry {

void write_error_members(JsonWriter& w, const ErrorReport& e) {
    w.key("x_mm").number(e.x_mm);
    w.key("y_mm").number(e.y_mm);
    w.key("z_mm").number(e.z_mm);
    w.key("pitch_deg").number(e.pitch_deg);
    w.key("yaw_deg").number(e.yaw_deg);
    w.key("roll_deg").number(e.roll_deg);
}

std::size_t encode_datagram(const FrameReport& r, const SendStamp& stamp, std::span<char> out) {
    JsonWriter w(out);
    w.begin_object();
    w.key("v").integer(kSchemaVersion);
    w.key("seq").unsigned_integer(stamp.seq);
    w.key("frame").unsigned_integer(r.frame);
    w.key("sequence").unsigned_integer(r.sequence);
    w.key("capture_ns").integer(r.capture_ns);
    w.key("sent_ns").integer(stamp.sent_ns);
    w.key("sent_realtime_ns").integer(stamp.sent_realtime_ns);
    w.key("state").string(r.state);
    w.key("found").boolean(r.found);
    w.key("degraded").boolean(r.degraded);
    if (r.found) {
        w.key("T_camera_target").begin_array();
        for (double v : r.T_camera_target) w.number(v);
        w.end_array();
    }
    if (r.has_goal) w.key("goal").string(r.goal);
    if (r.has_error) {
        w.key("error").begin_object();
        write_error_members(w, r.error);
        w.end_object();
        w.key("within_tolerance").boolean(r.within_tolerance);
    }
    w.end_object();
    return w.ok() ? w.size() : 0;
}

}  // namespace teleaid::telemetry
