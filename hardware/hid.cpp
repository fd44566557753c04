#include "hardware/hid.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"

namespace mofrag::hardware {

namespace {

constexpr std::array<std::string_view, 7> kActions = {"toggle", "start", "stop", "next", "retake", "skip", "mark"};

struct NamedKey {
    std::string_view name;
    int usage;
};

// HID Usage Tables, keyboard/keypad page (0x07).
constexpr NamedKey kKeys[] = {
    {"enter", 0x28},     {"escape", 0x29},    {"backspace", 0x2a}, {"tab", 0x2b},       {"space", 0x2c},
    {"insert", 0x49},    {"home", 0x4a},      {"pageup", 0x4b},    {"delete", 0x4c},    {"end", 0x4d},
    {"pagedown", 0x4e},  {"right", 0x4f},     {"left", 0x50},      {"down", 0x51},      {"up", 0x52},
    {"leftctrl", 0xe0},  {"leftshift", 0xe1}, {"leftalt", 0xe2},   {"leftmeta", 0xe3},  {"rightctrl", 0xe4},
    {"rightshift", 0xe5}, {"rightalt", 0xe6}, {"rightmeta", 0xe7},
};

std::string lower(std::string_view s) {
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return out;
}

std::optional<int> parse_int(std::string_view s, int base) {
    int v = 0;
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, base);
    if (ec != std::errc() || p != s.data() + s.size() || s.empty()) return std::nullopt;
    return v;
}

}  // namespace

std::string_view action_name(TriggerAction a) { return kActions[static_cast<size_t>(a)]; }

std::optional<TriggerAction> action_from_name(std::string_view name) {
    for (size_t k = 0; k < kActions.size(); ++k)
        if (kActions[k] == name) return static_cast<TriggerAction>(k);
    return std::nullopt;
}

std::optional<int> key_usage(std::string_view name) {
    const std::string n = lower(name);
    if (n.size() == 1 && n[0] >= 'a' && n[0] <= 'z') return 0x04 + (n[0] - 'a');
    if (n.size() == 1 && n[0] >= '1' && n[0] <= '9') return 0x1e + (n[0] - '1');
    if (n == "0") return 0x27;
    if (n.size() >= 2 && n[0] == 'f') {
        if (const auto f = parse_int(std::string_view(n).substr(1), 10); f && *f >= 1 && *f <= 12) return 0x3a + (*f - 1);
    }
    if (n.size() > 2 && n.compare(0, 2, "0x") == 0) {
        if (const auto u = parse_int(std::string_view(n).substr(2), 16); u && *u >= 0 && *u <= 0xff) return *u;
        return std::nullopt;
    }
    for (const NamedKey& k : kKeys)
        if (k.name == n) return k.usage;
    return std::nullopt;
}

std::string key_name(int usage) {
    if (usage >= 0x04 && usage <= 0x1d) return std::string(1, static_cast<char>('a' + (usage - 0x04)));
    if (usage >= 0x1e && usage <= 0x26) return std::string(1, static_cast<char>('1' + (usage - 0x1e)));
    if (usage == 0x27) return "0";
    if (usage >= 0x3a && usage <= 0x45) return "f" + std::to_string(usage - 0x3a + 1);
    for (const NamedKey& k : kKeys)
        if (k.usage == usage) return std::string(k.name);
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%02x", usage & 0xff);
    return buf;
}

ButtonMap default_pedal_map() {
    ButtonMap m;
    auto set = [&](std::initializer_list<std::string_view> keys, TriggerAction a) {
        for (auto k : keys) m.buttons[*key_usage(k)] = a;
    };
    set({"space", "enter", "f5"}, TriggerAction::toggle);
    set({"pagedown", "right", "n"}, TriggerAction::next);
    set({"pageup", "left", "r"}, TriggerAction::retake);
    set({"s"}, TriggerAction::skip);
    set({"m"}, TriggerAction::mark);
    return m;
}

ButtonMap parse_button_map(std::string_view json_text, const std::string& source) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(json_text);
    } catch (const nlohmann::json::exception& e) {
        throw FormatError(source, std::string("not JSON: ") + e.what());
    }
    if (!j.is_object()) throw FormatError(source, "a button map is a JSON object");
    ButtonMap m;
    const std::string kind = j.value("report", std::string("keyboard"));
    if (kind == "keyboard") m.kind = ReportKind::keyboard;
    else if (kind == "bits") m.kind = ReportKind::bits;
    else throw FormatError(source, "\"report\" must be \"keyboard\" or \"bits\", not \"" + kind + "\"");
    if (j.contains("report_id")) {
        const auto& id = j["report_id"];
        if (!id.is_number_integer() || id.get<long long>() < 0 || id.get<long long>() > 255)
            throw FormatError(source, "\"report_id\" must be an integer 0..255");
        m.report_id = id.get<int>();
    }
    if (!j.contains("buttons") || !j["buttons"].is_object() || j["buttons"].empty())
        throw FormatError(source, "\"buttons\" must be an object of at least one \"BUTTON\": \"ACTION\"");
    for (const auto& [button, action] : j["buttons"].items()) {
        std::optional<int> b;
        if (m.kind == ReportKind::keyboard) b = key_usage(button);
        else if (const auto bit = parse_int(button, 10); bit && *bit >= 0 && *bit < 2048) b = bit;
        if (!b)
            throw FormatError(source, "button \"" + button + "\": " +
                                          (m.kind == ReportKind::keyboard ? "not a key name" : "not a bit number 0..2047"));
        const auto a = action.is_string() ? action_from_name(action.get<std::string>()) : std::nullopt;
        if (!a)
            throw FormatError(source, "button \"" + button + "\": the action must be one of toggle, start, stop, next, "
                                      "retake, skip, mark");
        m.buttons[*b] = *a;
    }
    return m;
}

ButtonMap read_button_map(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open the button map");
    std::ostringstream ss;
    ss << in.rdbuf();
    return parse_button_map(ss.str(), path.string());
}

bool ReportDecoder::feed(std::span<const std::uint8_t> report, std::vector<ButtonEvent>* out, std::string* why) {
    auto fail = [&](const char* reason) {
        if (why) *why = reason;
        return false;
    };
    if (report_id_ >= 0) {
        if (report.empty()) return fail("empty report");
        if (report[0] != report_id_) return true;  // another report of the device
        report = report.subspan(1);
    }
    if (report.empty()) return fail("empty report");
    std::vector<int> now;
    if (kind_ == ReportKind::keyboard) {
        if (report.size() < 3) return fail("a keyboard report has at least 3 bytes (modifiers, reserved, keys)");
        for (int b = 0; b < 8; ++b)
            if (report[0] & (1u << b)) now.push_back(0xe0 + b);
        for (size_t k = 2; k < report.size(); ++k) {
            if (report[k] == 0x01) return true;  // ErrorRollOver: the keys are not known
            if (report[k] >= 0x04) now.push_back(report[k]);
        }
    } else {
        for (size_t k = 0; k < report.size(); ++k)
            for (int b = 0; b < 8; ++b)
                if (report[k] & (1u << b)) now.push_back(static_cast<int>(k * 8) + b);
    }
    std::sort(now.begin(), now.end());
    now.erase(std::unique(now.begin(), now.end()), now.end());
    if (out) {
        for (int b : held_)
            if (!std::binary_search(now.begin(), now.end(), b)) out->push_back({b, false});
        for (int b : now)
            if (!std::binary_search(held_.begin(), held_.end(), b)) out->push_back({b, true});
    }
    held_ = std::move(now);
    return true;
}

std::vector<TriggerAction> actions_for(const ButtonMap& map, const std::vector<ButtonEvent>& events) {
    std::vector<TriggerAction> out;
    for (const ButtonEvent& e : events)
        if (e.pressed)
            if (const auto it = map.buttons.find(e.button); it != map.buttons.end()) out.push_back(it->second);
    return out;
}

TriggerSpec parse_trigger_spec(std::string_view spec) {
    auto bad = [&] {
        return UsageError("--trigger must be VID:PID[:MAP] with hexadecimal USB ids (e.g. 0c45:7403), not '" +
                          std::string(spec) + "'");
    };
    const auto c1 = spec.find(':');
    if (c1 == std::string_view::npos) throw bad();
    const auto c2 = spec.find(':', c1 + 1);
    const std::string_view v = spec.substr(0, c1);
    const std::string_view p = spec.substr(c1 + 1, c2 == std::string_view::npos ? std::string_view::npos : c2 - c1 - 1);
    const auto vid = v.size() <= 4 ? parse_int(v, 16) : std::nullopt;
    const auto pid = p.size() <= 4 ? parse_int(p, 16) : std::nullopt;
    if (!vid || !pid) throw bad();
    TriggerSpec t;
    t.vendor = static_cast<std::uint16_t>(*vid);
    t.product = static_cast<std::uint16_t>(*pid);
    if (c2 != std::string_view::npos) {
        t.map_path = std::string(spec.substr(c2 + 1));
        if (t.map_path.empty()) throw bad();
    }
    return t;
}

}  // namespace mofrag::hardware
