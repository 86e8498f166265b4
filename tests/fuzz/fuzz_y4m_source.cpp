// The Y4M file source as the capture thread drives it (capture/y4m_source.hpp): frames grabbed
// and held (up to the pool), their pixels read, released; on an error the source is stopped and
// started again, as the pipeline does. A damaged file ends in an error or kEnd, never a crash.
#include <cstdint>
#include <vector>

#include "fuzz_support.hpp"
#include "teleaid/capture/y4m_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    teleaid::fuzz::MemFile file(data, size);
    if (!file.ok()) return 0;
    teleaid::FileSourceOptions options;
    options.path = file.path();
    options.buffers = 3;
    options.paced = false;
    teleaid::Y4mSource source(options);
    std::vector<teleaid::CapturedFrame> held;
    int restarts = 0;
    if (!source.start().ok()) return 0;
    if (static_cast<std::size_t>(source.width()) * static_cast<std::size_t>(source.height()) > size) return 0;
    for (int i = 0; i < 64; ++i) {
        teleaid::CapturedFrame frame;
        const auto got = source.grab(frame, 0);
        bool restart = !got.ok();
        if (got.ok() && *got == teleaid::GrabStatus::kFrame) {
            // Every pixel of a held frame is readable (ASan checks).
            unsigned sum = 0;
            for (int y = 0; y < frame.luma.height; ++y) sum += frame.luma.row(y)[frame.luma.width - 1];
            volatile unsigned sink = sum;
            (void)sink;
            held.push_back(frame);
        }
        if (got.ok() && *got == teleaid::GrabStatus::kEnd) break;
        if ((got.ok() && *got == teleaid::GrabStatus::kStarved) || held.size() == 3 || restart) {
            for (const auto& f : held) source.release(f);
            held.clear();
        }
        if (restart) {
            source.stop();
            if (++restarts > 2 || !source.start().ok()) return 0;
        }
    }
    for (const auto& f : held) source.release(f);
    return 0;
}
