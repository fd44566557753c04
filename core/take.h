#pragma once
#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_frame.h"
#include "core/marker_layout.h"

namespace mofrag {

/// A labelled interval of a take: a phone (ARPAbet / Festival name) or a word.
struct Segment {
    std::string label;
    double start_s = 0;  ///< seconds from the take's first frame
    double end_s = 0;    ///< seconds, > start_s
    double duration() const { return end_s - start_s; }
    bool operator==(const Segment&) const = default;
};
using PhoneSegment = Segment;
using WordSegment = Segment;

/// A time-stamped event (C3D EVENT group or header event).
struct Event {
    std::string label;
    std::string context;      ///< e.g. "Left", "Right", "General"; may be empty
    std::string description;
    double time_s = 0;        ///< seconds from the take's first frame
    bool operator==(const Event&) const = default;
};

/// PCM audio, interleaved float samples in [-1, 1].
struct Audio {
    int sample_rate = 16000;
    int channels = 1;
    std::vector<float> samples;  ///< #frames × channels, interleaved
    double duration_s() const {
        return sample_rate > 0 && channels > 0
                   ? static_cast<double>(samples.size()) / channels / sample_rate
                   : 0.0;
    }
};

/// Analog channels stored alongside points (C3D ANALOG group), already scaled:
/// value = (raw - offset) * scale * gen_scale, in the channel's units.
struct AnalogData {
    double rate_hz = 0;
    std::vector<std::string> labels;
    std::vector<std::string> units;
    std::vector<double> scale;   ///< per channel ANALOG:SCALE as read
    std::vector<double> offset;  ///< per channel ANALOG:OFFSET as read
    double gen_scale = 1;        ///< ANALOG:GEN_SCALE
    Eigen::MatrixXd samples;     ///< #samples × #channels (scaled values)
};

/// A recorded or generated take: markers over time plus whatever came with them.
struct Take {
    MarkerLayout layout;
    double rate_hz = 0;              ///< marker frame rate
    std::int64_t first_frame = 1;    ///< number of the first frame as stored (C3D header, 1-based)
    std::string units = "mm";        ///< POINT:UNITS; positions are in these units
    std::vector<MarkerFrame> frames;
    std::vector<Event> events;
    std::optional<Audio> audio;
    std::optional<AnalogData> analog;
    std::vector<PhoneSegment> phones;
    std::vector<WordSegment> words;
    std::optional<Timecode> start_timecode;         ///< timecode of the first frame, if known
    std::map<std::string, std::string> metadata;  ///< free-form: subject, source, tool, …

    std::int64_t frame_count() const { return static_cast<std::int64_t>(frames.size()); }
    double duration_s() const { return rate_hz > 0 ? static_cast<double>(frames.size()) / rate_hz : 0; }
    int marker_count() const { return layout.size(); }
};

/// Copies the markers of `take` into the row order of `layout` (by name); markers missing
/// from the take come out occluded. Returns the names of `layout` not found in the take.
std::vector<std::string> reorder_markers(Take& take, const MarkerLayout& layout);

}  // namespace mofrag
