#pragma once
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::replay {

/// How strictly read_c3d treats a badly formatted file.
struct C3dReadOptions {
    /// Lenient (default): read what is readable, one warning per problem.
    /// Strict: throw FormatError on the first problem.
    bool strict = false;
    /// Receives one line per problem in lenient mode; default prints "mofrag: warning: …" to stderr.
    std::function<void(const std::string&)> warn;
    /// Also read ANALOG channels (off saves memory for marker-only work).
    bool read_analog = true;
    /// Samples stored at exactly (0, 0, 0) with a non-negative residual. Many writers mark
    /// an occluded marker that way instead of with a negative residual, so by default they
    /// come out Occluded; Valid keeps them as measured positions at the origin.
    enum class ZeroSamples { Occluded, Valid };
    ZeroSamples zeros = ZeroSamples::Occluded;
};

/// Reads a C3D file (Intel, DEC, MIPS; integer or float; any block layout) into a Take.
/// Positions in POINT:UNITS (usually mm) after the POINT scale; samples whose residual word
/// is negative come out Occluded (and those at (0, 0, 0), see C3dReadOptions::zeros).
/// Labels and descriptions come out as UTF-8 (8-bit text that is not UTF-8 is read as
/// Latin-1, with a warning). Throws FormatError / IoError.
Take read_c3d(const std::filesystem::path& path, const C3dReadOptions& options = {});

/// Same as read_c3d, from bytes in memory (`name` is used in messages).
Take read_c3d_bytes(const std::string& bytes, const std::filesystem::path& name,
                    const C3dReadOptions& options = {});

/// Writes an Intel, float C3D that re-reads identically: labels, rate, occlusion (negative
/// residual), residuals, events, timecode, analog. Throws IoError, or Error for a take that
/// cannot be written (e.g. > 2^31 frames).
void write_c3d(const std::filesystem::path& path, const Take& take);

/// Same as write_c3d, into bytes in memory.
std::string write_c3d_bytes(const Take& take);

/// The analog rate at which audio of `audio_rate` Hz is stored beside points at
/// `point_rate_hz`: a whole multiple of the point rate, as Vicon systems store it — the
/// least common multiple of the two when it is at most 4× the audio rate (48 kHz for 16 or
/// 48 kHz audio at 120 Hz), else the first multiple of the point rate at or above the audio
/// rate. 0 when either rate is not positive or the point rate is not a whole number of Hz.
int analog_rate_for_audio(int audio_rate, double point_rate_hz);

/// Audio as ANALOG channels (one per audio channel, labelled "Audio", "Audio2", …, units
/// "PCM", scale 1/32768 so 16-bit samples are stored exactly) at analog_rate_for_audio,
/// `frames` point frames long: analog sample i is the audio at time i / analog rate
/// (linear interpolation; where the analog rate is a whole multiple of the audio rate every
/// audio sample is stored unchanged), silence past the audio's end. Throws UsageError for
/// rates no analog rate fits.
AnalogData audio_as_analog(const Audio& audio, double point_rate_hz, std::int64_t frames);

/// The analog channels labelled "Audio…" as audio at the analog rate; std::nullopt if none.
std::optional<Audio> analog_audio(const AnalogData& analog);

/// What a C3D file says about itself, beyond the Take (for `mofrag inspect`).
struct C3dInfo {
    std::string processor;        ///< "Intel", "DEC" or "MIPS"
    bool float_storage = false;   ///< true: 32-bit float samples; false: 16-bit integers
    double point_scale = 0;       ///< POINT:SCALE (header value when the parameter is absent)
    int point_count = 0;          ///< points stored per frame (header word 2)
    int header_first_frame = 0;   ///< header word 4
    int header_last_frame = 0;    ///< header word 5
    int analog_channels = 0;      ///< analog channels stored
    int analog_ratio = 0;         ///< analog samples per channel per point frame
    int parameter_block = 0;      ///< 1-based block of the parameter section
    int data_block = 0;           ///< 1-based block of the data section
    int header_event_count = 0;   ///< events in the header event table
    std::vector<std::string> groups;  ///< parameter groups in file order
    /// POINT:LABELS of the stored points as written (trimmed, UTF-8): duplicates and empty
    /// entries kept; fewer than point_count when the file has fewer. Take::layout holds the
    /// unique names made from them.
    std::vector<std::string> labels;
    bool has_units = false;           ///< POINT:UNITS present (Take::units is "mm" without it)
    std::int64_t zero_samples = 0;    ///< samples at exactly (0, 0, 0) with a non-negative residual
    std::vector<std::string> warnings;  ///< problems found (lenient read)
};

/// Reads `bytes` like read_c3d_bytes and also returns what the file says about itself.
/// Warnings are both passed to options.warn and collected in info->warnings.
Take read_c3d_bytes_info(const std::string& bytes, const std::filesystem::path& name,
                         const C3dReadOptions& options, C3dInfo* info);

/// Reads a file like read_c3d and also returns what the file says about itself.
Take read_c3d_info(const std::filesystem::path& path, const C3dReadOptions& options, C3dInfo* info);

/// A C3D written while it is being recorded: frames are appended to the data section and
/// the frame counts in the header and parameters are rewritten in place on every flush, so
/// a file cut short by a killed process re-reads (lenient) with every flushed frame.
/// Writes Intel float files like write_c3d. Not thread-safe: use from one thread.
class C3dStreamWriter {
public:
    C3dStreamWriter() = default;
    ~C3dStreamWriter();  ///< closes (finalises) if still open; errors are swallowed
    C3dStreamWriter(const C3dStreamWriter&) = delete;
    C3dStreamWriter& operator=(const C3dStreamWriter&) = delete;

    /// Creates `path` for frames of `layout` at `rate_hz` (> 0), first frame numbered
    /// `first_frame`; `start` is the timecode of the first frame, if known. Throws IoError.
    void open(const std::filesystem::path& path, const MarkerLayout& layout, double rate_hz,
              const std::optional<Timecode>& start = std::nullopt, std::int64_t first_frame = 1,
              const std::string& units = "mm");
    /// Appends one frame (#markers × 3 mm, rows as the layout; occluded rows are written with
    /// residual -1). Buffers in memory sized at open(); flushes itself at least every ~0.25 s
    /// of data. Throws IoError on a write failure, Error if the frame size differs.
    void append(const MarkerFrame& frame);
    /// Adds points: `layout` is the open layout with markers appended (at least one more).
    /// The frames so far get the new points occluded; the file is rewritten once, through
    /// PATH.tmp renamed over it, so a process killed meanwhile leaves the file as it was
    /// (with every flushed frame). Later frames have layout.size() rows. Throws IoError, Error
    /// (a layout that is not the open one extended).
    void widen(const MarkerLayout& layout);
    /// Writes buffered frames and rewrites the frame counts in place.
    void flush();
    /// Flushes, pads the data to a whole block and closes the file. Safe to call twice.
    void close();

    bool is_open() const { return fd_ >= 0; }
    /// Frames appended so far.
    std::int64_t frame_count() const { return frames_; }

private:
    void write_counts();
    std::filesystem::path path_;
    int fd_ = -1;
    int markers_ = 0;
    MarkerLayout layout_;              // kept to rebuild the head when points are added
    std::optional<Timecode> start_;
    std::string units_;
    double rate_hz_ = 0;
    std::int64_t first_frame_ = 1;
    std::int64_t frames_ = 0;          // appended
    std::int64_t frames_written_ = 0;  // on disk
    std::int64_t data_offset_ = 0;     // byte of the first frame
    std::int64_t flush_every_ = 1;     // frames
    std::vector<unsigned char> buffer_;
    std::size_t buffered_ = 0;         // bytes in buffer_
    // Byte offsets of the fields rewritten on each flush (-1 when absent).
    std::int64_t off_point_frames_ = -1, off_long_frames_ = -1, off_trial_end_ = -1;
};

}  // namespace mofrag::replay
