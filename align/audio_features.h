#pragma once
// Audio as the aligner reads it: mono 16 kHz, and SphinxBase's MFCC front end.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/take.h"

namespace mofrag::align {

/// Rate everything in align/ works at (the acoustic model's), Hz.
constexpr int kAlignRate = 16000;

/// `audio` (any rate, any channel count) as mono at 16 kHz: channels averaged, resampled with
/// a windowed-sinc low-pass (Kaiser, 32 zero crossings) when the rate differs.
Audio mono_16k(const Audio& audio);

/// Samples of mono 16 kHz audio as 16-bit PCM (clipped), what PocketSphinx takes.
std::vector<std::int16_t> pcm16(const Audio& mono16k);

/// MFCCs of mono 16 kHz audio from SphinxBase's front end (fe_*) with the US English model's
/// parameters (25 mel filters 130–6800 Hz, 13 cepstra, lifter 22), no silence removal, no dither.
/// frame_rate: frames per second (100 = the decoder's 10 ms). Frame i starts at sample
/// i·16000/frame_rate. Returns #frames × 13 (c0 first).
Eigen::MatrixXf mfcc(const Audio& mono16k, int frame_rate);

/// Per-frame energy in dBFS (RMS of 25 ms windows, one per 1/frame_rate s), #frames.
Eigen::VectorXf frame_energy_db(const Audio& mono16k, int frame_rate);

}  // namespace mofrag::align
