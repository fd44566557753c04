#pragma once
// Foot pedals, button boxes and trigger boxes on USB HID: their input reports decoded into
// button edges, and buttons mapped to session actions.
//
// Two report layouts cover the common devices:
// - keyboard: a boot-protocol keyboard report, [modifiers, reserved, key1..key6] (8 bytes;
//   most foot pedals are keyboards that send a programmed key). Buttons are HID keyboard
//   usages (page 7): the keys 0x04.. and the modifiers 0xE0..0xE7. A report whose key array
//   holds ErrorRollOver (0x01) says "too many keys" and changes nothing.
// - bits: every byte of the report is a bitfield of buttons, button k = bit k % 8 of byte
//   k / 8 (button boxes and pedals that are HID gamepads or vendor devices).
// A map may give a report id: reports must then start with that byte, which is stripped;
// reports with another id are ignored.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/take_command.h"

namespace mofrag::hardware {

/// What a button does in a session or a recording: a take command (core/take_command.h).
using TriggerAction = TakeCommand;

/// "toggle", "start", "stop", "next", "retake", "skip", "mark".
std::string_view action_name(TriggerAction a);
/// Inverse of action_name; std::nullopt for an unknown name.
std::optional<TriggerAction> action_from_name(std::string_view name);

enum class ReportKind { keyboard, bits };

/// Buttons of one device and what each does.
struct ButtonMap {
    ReportKind kind = ReportKind::keyboard;
    int report_id = -1;                         ///< 0..255: reports start with it; -1: no id byte
    std::map<int, TriggerAction> buttons;       ///< keyboard: HID usage; bits: bit index
};

/// HID keyboard usage of a key name ("a".."z", "0".."9", "enter", "escape", "backspace", "tab",
/// "space", "f1".."f12", "right", "left", "down", "up", "pageup", "pagedown", "home", "end",
/// "insert", "delete", "leftctrl", "leftshift", "leftalt", "leftmeta", "rightctrl",
/// "rightshift", "rightalt", "rightmeta"; or "0xNN"). std::nullopt for an unknown name.
std::optional<int> key_usage(std::string_view name);
/// The name key_usage reads, or "0xNN" for a usage without one.
std::string key_name(int usage);

/// The map for keyboard pedals when none is given: space, enter and F5 toggle recording;
/// pagedown, right and n go to the next prompt; pageup, left and r retake; s skips; m marks.
ButtonMap default_pedal_map();

/// A map from JSON: {"report": "keyboard"|"bits", "report_id": N (optional),
/// "buttons": {"KEY or BIT": "ACTION", …}}; keys are key names for keyboard reports and bit
/// numbers (0..2047) for bits. Throws FormatError naming `source` and the entry.
ButtonMap read_button_map(const std::filesystem::path& path);
ButtonMap parse_button_map(std::string_view json_text, const std::string& source);

/// A button going down or up.
struct ButtonEvent {
    int button = 0;  ///< keyboard: HID usage; bits: bit index
    bool pressed = false;
};

/// Turns successive input reports of one device into button edges.
class ReportDecoder {
public:
    explicit ReportDecoder(const ButtonMap& map) : kind_(map.kind), report_id_(map.report_id) {}
    /// One input report as read from the device's interrupt endpoint. Appends the edges
    /// (releases first, then presses, each in ascending button order) to *out. Returns false,
    /// with the reason in *why, for a report the layout cannot hold (a keyboard report shorter
    /// than 3 bytes, an empty report); the state is unchanged then.
    bool feed(std::span<const std::uint8_t> report, std::vector<ButtonEvent>* out, std::string* why = nullptr);
    /// Buttons held now, ascending.
    const std::vector<int>& held() const { return held_; }

private:
    ReportKind kind_;
    int report_id_;
    std::vector<int> held_;
};

/// The actions of the presses among `events` (releases do nothing), in order.
std::vector<TriggerAction> actions_for(const ButtonMap& map, const std::vector<ButtonEvent>& events);

/// `--trigger VID:PID[:MAP]`: USB vendor and product ids in hex and an optional map file.
struct TriggerSpec {
    std::uint16_t vendor = 0, product = 0;
    std::string map_path;  ///< empty: default_pedal_map()
};
/// Throws UsageError for anything but 4-digit-or-shorter hex ids.
TriggerSpec parse_trigger_spec(std::string_view spec);

}  // namespace mofrag::hardware
