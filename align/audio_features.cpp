#include "align/audio_features.h"

#include <sphinxbase/fe.h>
#include <sphinxbase/cmd_ln.h>
#include <sphinxbase/err.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

#include "core/error.h"

namespace mofrag::align {

namespace {

// Zeroth-order modified Bessel function, for the Kaiser window.
double bessel_i0(double x) {
    double sum = 1, term = 1;
    for (int k = 1; k < 50; ++k) {
        term *= (x / (2 * k)) * (x / (2 * k));
        sum += term;
        if (term < 1e-12 * sum) break;
    }
    return sum;
}

}  // namespace

// No resampling library is among the project's dependencies (libsndfile reads but does not
// convert rates); a direct windowed-sinc filter is short and exact enough for features.
Audio mono_16k(const Audio& audio) {
    Audio mono;
    mono.sample_rate = audio.sample_rate;
    mono.channels = 1;
    const int ch = std::max(1, audio.channels);
    const size_t n = audio.samples.size() / static_cast<size_t>(ch);
    mono.samples.resize(n);
    for (size_t i = 0; i < n; ++i) {
        float s = 0;
        for (int c = 0; c < ch; ++c) s += audio.samples[i * static_cast<size_t>(ch) + static_cast<size_t>(c)];
        mono.samples[i] = s / static_cast<float>(ch);
    }
    if (audio.sample_rate == kAlignRate || n == 0 || audio.sample_rate <= 0) {
        mono.sample_rate = kAlignRate;
        return mono;
    }
    const double ratio = static_cast<double>(kAlignRate) / audio.sample_rate;
    const double cutoff = std::min(1.0, ratio) * 0.95;  // of the input Nyquist
    constexpr int zeros = 32;
    const double half_width = zeros / cutoff;           // input samples each side
    const double beta = 8.0, i0b = bessel_i0(beta);
    Audio out;
    out.sample_rate = kAlignRate;
    out.channels = 1;
    const auto m = static_cast<size_t>(std::floor(static_cast<double>(n) * ratio));
    out.samples.resize(m);
    for (size_t k = 0; k < m; ++k) {
        const double t = static_cast<double>(k) / ratio;  // position in input samples
        const auto lo = static_cast<long>(std::ceil(t - half_width));
        const auto hi = static_cast<long>(std::floor(t + half_width));
        double acc = 0;
        for (long i = std::max(0L, lo); i <= std::min(static_cast<long>(n) - 1, hi); ++i) {
            const double x = static_cast<double>(i) - t;
            const double r = x / half_width;
            const double w = bessel_i0(beta * std::sqrt(std::max(0.0, 1 - r * r))) / i0b;
            const double a = M_PI * cutoff * x;
            const double sinc = std::abs(a) < 1e-9 ? 1.0 : std::sin(a) / a;
            acc += mono.samples[static_cast<size_t>(i)] * cutoff * sinc * w;
        }
        out.samples[k] = static_cast<float>(acc);
    }
    return out;
}

std::vector<std::int16_t> pcm16(const Audio& mono16k) {
    std::vector<std::int16_t> out(mono16k.samples.size());
    for (size_t i = 0; i < out.size(); ++i) {
        const double v = std::clamp(static_cast<double>(mono16k.samples[i]) * 32768.0, -32768.0, 32767.0);
        out[i] = static_cast<std::int16_t>(std::lrint(v));
    }
    return out;
}

Eigen::MatrixXf mfcc(const Audio& mono16k, int frame_rate) {
    MOFRAG_ASSERT(mono16k.sample_rate == kAlignRate && mono16k.channels == 1);
    MOFRAG_ASSERT(frame_rate > 0 && frame_rate <= 1000);
    static std::mutex m;  // SphinxBase's logging and config parsing are process-wide
    std::lock_guard<std::mutex> lock(m);
    err_set_logfp(nullptr);
    const std::string frate = std::to_string(frame_rate);
    cmd_ln_t* config = cmd_ln_init(nullptr, fe_get_args(), TRUE, "-samprate", "16000", "-frate", frate.c_str(),
                                   "-nfilt", "25", "-lowerf", "130", "-upperf", "6800", "-ncep", "13",
                                   "-lifter", "22", "-transform", "dct", "-dither", "no", "-remove_dc", "yes",
                                   "-remove_silence", "no", "-nfft", "512", nullptr);
    if (!config) throw Error("SphinxBase rejects the MFCC front-end parameters");
    fe_t* fe = fe_init_auto_r(config);
    if (!fe) {
        cmd_ln_free_r(config);
        throw Error("SphinxBase cannot start its MFCC front end");
    }
    const std::vector<std::int16_t> pcm = pcm16(mono16k);
    mfcc_t** cep = nullptr;
    int32 nframes = 0;
    Eigen::MatrixXf out;
    if (!pcm.empty() && fe_process_utt(fe, pcm.data(), pcm.size(), &cep, &nframes) >= 0 && cep && nframes > 0) {
        const int ncep = fe_get_output_size(fe);
        out.resize(nframes, ncep);
        for (int i = 0; i < nframes; ++i)
            for (int j = 0; j < ncep; ++j) out(i, j) = MFCC2FLOAT(cep[i][j]);
    }
    if (cep) fe_free_2d(cep);
    fe_free(fe);
    cmd_ln_free_r(config);  // the front end held its own reference
    return out;
}

Eigen::VectorXf frame_energy_db(const Audio& mono16k, int frame_rate) {
    const auto shift = static_cast<size_t>(kAlignRate / frame_rate);
    const size_t win = 400;
    const size_t n = mono16k.samples.size();
    const size_t frames = n == 0 ? 0 : (n + shift - 1) / shift;
    Eigen::VectorXf e(static_cast<Eigen::Index>(frames));
    for (size_t f = 0; f < frames; ++f) {
        double sum = 0;
        size_t count = 0;
        for (size_t i = f * shift; i < std::min(n, f * shift + win); ++i, ++count)
            sum += static_cast<double>(mono16k.samples[i]) * mono16k.samples[i];
        e(static_cast<Eigen::Index>(f)) =
            static_cast<float>(10 * std::log10(std::max(1e-12, sum / std::max<size_t>(1, count))));
    }
    return e;
}

}  // namespace mofrag::align
