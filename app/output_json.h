#pragma once
// The `outputs` array of the JSON summaries of `stream`, `puppet` and `view --feed --live-link`.
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "stream/udp_out.h"

namespace mofrag::app {

/// One object per output: what it sends to, frames, datagrams and bytes sent, send errors.
inline nlohmann::json outputs_json(const std::vector<std::unique_ptr<stream::FaceOutput>>& outputs) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& o : outputs) {
        const auto st = o->stats();
        a.push_back({{"output", o->describe()}, {"frames", st.frames}, {"datagrams", st.datagrams},
                     {"bytes", st.bytes}, {"errors", st.errors}});
    }
    return a;
}

}  // namespace mofrag::app
