// HID input reports of foot pedals and button boxes, decoded from report bytes as the
// devices send them (boot keyboard reports; bitfield reports), and mapped to actions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

#include "core/error.h"
#include "hardware/hid.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::hardware;

namespace {

std::vector<ButtonEvent> feed(ReportDecoder& d, std::vector<std::uint8_t> bytes) {
    std::vector<ButtonEvent> out;
    std::string why;
    EXPECT_TRUE(d.feed(bytes, &out, &why)) << why;
    return out;
}

}  // namespace

// A keyboard pedal pressed and released (HID usage 0x2c is the space bar): one press, one
// release, nothing for a repeated report of the same state.
TEST(HidReports, KeyboardPedalPressAndRelease) {
    const ButtonMap map = default_pedal_map();
    ReportDecoder d(map);
    auto e = feed(d, {0, 0, 0x2c, 0, 0, 0, 0, 0});
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].button, 0x2c);
    EXPECT_TRUE(e[0].pressed);
    EXPECT_EQ(actions_for(map, e), std::vector<TriggerAction>{TriggerAction::toggle});
    EXPECT_TRUE(feed(d, {0, 0, 0x2c, 0, 0, 0, 0, 0}).empty());  // still held: no edge
    e = feed(d, {0, 0, 0, 0, 0, 0, 0, 0});
    ASSERT_EQ(e.size(), 1u);
    EXPECT_FALSE(e[0].pressed);
    EXPECT_TRUE(actions_for(map, e).empty());  // a release does nothing
}

// Three pedals held in turn: 'n' (0x11) then also 'r' (0x15) in the second slot, then 'n'
// released while 'r' moved to the first slot; modifiers are buttons too (left shift).
TEST(HidReports, KeyboardRolloverAndModifiers) {
    const ButtonMap map = default_pedal_map();
    ReportDecoder d(map);
    EXPECT_EQ(actions_for(map, feed(d, {0, 0, 0x11, 0, 0, 0, 0, 0})), std::vector<TriggerAction>{TriggerAction::next});
    EXPECT_EQ(actions_for(map, feed(d, {0, 0, 0x11, 0x15, 0, 0, 0, 0})), std::vector<TriggerAction>{TriggerAction::retake});
    auto e = feed(d, {0x02, 0, 0x15, 0, 0, 0, 0, 0});  // 'n' up, 'r' still down, left shift down
    ASSERT_EQ(e.size(), 2u);
    EXPECT_EQ(e[0].button, 0x11);
    EXPECT_FALSE(e[0].pressed);
    EXPECT_EQ(e[1].button, 0xe1);
    EXPECT_TRUE(e[1].pressed);
    EXPECT_EQ(d.held(), (std::vector<int>{0x15, 0xe1}));
    // ErrorRollOver in every slot: the keys are not known, nothing changes.
    EXPECT_TRUE(feed(d, {0, 0, 1, 1, 1, 1, 1, 1}).empty());
    EXPECT_EQ(d.held(), (std::vector<int>{0x15, 0xe1}));
}

// A bitfield device with a report id: buttons are bits; another report id is ignored.
TEST(HidReports, BitfieldButtonsWithReportId) {
    const ButtonMap map = parse_button_map(R"({"report": "bits", "report_id": 1,
        "buttons": {"0": "start", "1": "stop", "9": "mark"}})", "pedal.json");
    ReportDecoder d(map);
    EXPECT_EQ(actions_for(map, feed(d, {1, 0x01, 0x00})), std::vector<TriggerAction>{TriggerAction::start});
    EXPECT_TRUE(feed(d, {2, 0xff, 0xff}).empty());  // report 2: not the buttons
    auto e = feed(d, {1, 0x02, 0x02});             // bit 0 up, bits 1 and 9 down
    ASSERT_EQ(e.size(), 3u);
    EXPECT_EQ(actions_for(map, e), (std::vector<TriggerAction>{TriggerAction::stop, TriggerAction::mark}));
    std::string why;
    EXPECT_FALSE(d.feed(std::vector<std::uint8_t>{}, nullptr, &why));
    EXPECT_NE(why.find("empty"), std::string::npos);
    ReportDecoder k(default_pedal_map());
    EXPECT_FALSE(k.feed(std::vector<std::uint8_t>{0, 0}, nullptr, &why));
    EXPECT_EQ(k.held().size(), 0u);
}

TEST(HidMaps, KeyNamesRoundTrip) {
    for (const char* n : {"a", "z", "1", "0", "enter", "space", "f1", "f12", "pagedown", "leftshift", "rightmeta"}) {
        const auto u = key_usage(n);
        ASSERT_TRUE(u) << n;
        EXPECT_EQ(key_name(*u), n);
    }
    EXPECT_EQ(key_usage("A"), 0x04);
    EXPECT_EQ(key_usage("0x2c"), 0x2c);
    EXPECT_FALSE(key_usage("f13"));
    EXPECT_FALSE(key_usage("pedal"));
}

TEST(HidMaps, BadMapsNameTheProblem) {
    auto message = [](const char* json) {
        try {
            parse_button_map(json, "map.json");
        } catch (const FormatError& e) {
            return std::string(e.what());
        }
        return std::string("(accepted)");
    };
    EXPECT_NE(message("[1,2]").find("object"), std::string::npos);
    EXPECT_NE(message(R"({"buttons": {"space": "jump"}})").find("action"), std::string::npos);
    EXPECT_NE(message(R"({"buttons": {"pedal": "start"}})").find("\"pedal\""), std::string::npos);
    EXPECT_NE(message(R"({"report": "bits", "buttons": {"x": "start"}})").find("bit number"), std::string::npos);
    EXPECT_NE(message(R"({"report": "mouse", "buttons": {"a": "start"}})").find("report"), std::string::npos);
    EXPECT_NE(message(R"({"report_id": 300, "buttons": {"a": "start"}})").find("report_id"), std::string::npos);
    EXPECT_NE(message(R"({"buttons": {}})").find("buttons"), std::string::npos);
    EXPECT_NE(message("{").find("not JSON"), std::string::npos);
}

TEST(HidMaps, TriggerSpecs) {
    const TriggerSpec t = parse_trigger_spec("0c45:7403");
    EXPECT_EQ(t.vendor, 0x0c45);
    EXPECT_EQ(t.product, 0x7403);
    EXPECT_TRUE(t.map_path.empty());
    EXPECT_EQ(parse_trigger_spec("05f3:00ff:pedal.json").map_path, "pedal.json");
    for (const char* bad : {"", "0c45", "0c45:", "xyz:7403", "0c45:74031", "0c45:7403:"})
        EXPECT_THROW(parse_trigger_spec(bad), UsageError) << bad;
}

// `mofrag devices --json` lists exactly the machine's /dev/video* nodes (none on a machine
// without cameras) and exits 0 with or without a USB bus.
TEST(DevicesCommand, ListsTheVideoNodesOfThisMachine) {
    namespace fs = std::filesystem;
    if (!fs::exists(test::mofrag_binary())) GTEST_SKIP() << "mofrag binary not built";
    const auto r = test::run_command(test::mofrag_binary().string() + " devices --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    size_t nodes = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/dev", ec)) nodes += e.path().filename().string().rfind("video", 0) == 0;
    EXPECT_EQ(j.at("video").size(), nodes);
    EXPECT_TRUE(j.at("usb_hid").is_array());
    for (const auto& d : j.at("usb_hid")) EXPECT_EQ(d.at("id").get<std::string>().size(), 9u);
}

// `view --feed --trigger` and `view … --session --trigger` with no such pedal fail at once,
// before the window opens or the feed is reached, with one line naming the device and why;
// a pedal on a take file (no feed to record) is a usage error.
TEST(TriggerCommand, ViewWithoutThePedalFailsAtOnce) {
    const std::string bin = test::mofrag_binary().string();
    const auto r = test::run_command(bin + " view --feed 127.0.0.1:9 --trigger 0c45:7403");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("trigger 0c45:7403"), std::string::npos) << r.err;
    const bool reason = r.err.find("no such USB device") != std::string::npos || r.err.find("no USB on this machine") != std::string::npos;
    EXPECT_TRUE(reason) << r.err;
    const auto dir = test::temp_dir("view_trigger");
    test::write_file(dir / "p.txt", "one prompt\n");
    const auto s = test::run_command(bin + " view --feed 127.0.0.1:9 --session " + (dir / "c").string() + " --prompts " +
                                     (dir / "p.txt").string() + " --audio-in /nonexistent.wav --trigger 0c45:7403");
    EXPECT_EQ(s.exit_code, 1) << s.err;
    EXPECT_NE(s.err.find("trigger 0c45:7403"), std::string::npos) << s.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "c"));
    const auto t = test::run_command(bin + " view take.c3d --trigger 0c45:7403");
    EXPECT_EQ(t.exit_code, 2) << t.err;
    EXPECT_NE(t.err.find("--trigger needs --feed"), std::string::npos) << t.err;
}
