#include "stream/udp_out.h"

#include <asio.hpp>
#include <charconv>

#include "core/error.h"

namespace mofrag::stream {

Endpoint parse_endpoint(const std::string& text, const std::string& option) {
    std::string host, port;
    if (!text.empty() && text.front() == '[') {
        const auto close = text.find(']');
        if (close == std::string::npos || close + 1 >= text.size() || text[close + 1] != ':')
            throw UsageError(option + ": '" + text + "' is not [HOST]:PORT");
        host = text.substr(1, close - 1);
        port = text.substr(close + 2);
    } else {
        const auto colon = text.rfind(':');
        if (colon == std::string::npos) throw UsageError(option + ": '" + text + "' is not HOST:PORT");
        host = text.substr(0, colon);
        port = text.substr(colon + 1);
    }
    if (host.empty()) throw UsageError(option + ": '" + text + "' has no host");
    unsigned value = 0;
    const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
    if (port.empty() || ec != std::errc() || end != port.data() + port.size() || value < 1 || value > 65535)
        throw UsageError(option + ": port '" + port + "' is not a number from 1 to 65535");
    return {host, static_cast<std::uint16_t>(value)};
}

SendStats FaceOutput::stats() const noexcept {
    SendStats s;
    s.frames = frames_.load(std::memory_order_relaxed);
    s.datagrams = datagrams_.load(std::memory_order_relaxed);
    s.bytes = bytes_.load(std::memory_order_relaxed);
    s.errors = errors_.load(std::memory_order_relaxed);
    return s;
}

void FaceOutput::count_datagram(bool sent, std::size_t bytes) noexcept {
    if (sent) {
        datagrams_.fetch_add(1, std::memory_order_relaxed);
        bytes_.fetch_add(static_cast<std::int64_t>(bytes), std::memory_order_relaxed);
    } else {
        errors_.fetch_add(1, std::memory_order_relaxed);
    }
}

struct UdpSocket::Impl {
    asio::io_context io;
    asio::ip::udp::socket socket{io};
    asio::ip::udp::endpoint to;
};

UdpSocket::UdpSocket(const Endpoint& to) : impl_(std::make_unique<Impl>()) {
    asio::error_code ec;
    asio::ip::udp::resolver resolver(impl_->io);
    const auto results = resolver.resolve(to.host, std::to_string(to.port), ec);
    if (ec || results.empty()) throw Error("unknown host '" + to.host + "' (" + ec.message() + ")");
    impl_->to = *results.begin();
    impl_->socket.open(impl_->to.protocol(), ec);
    if (!ec) impl_->socket.non_blocking(true, ec);
    if (ec) throw Error("cannot open a UDP socket to " + to.host + ": " + ec.message());
}

UdpSocket::~UdpSocket() = default;

bool UdpSocket::send(const std::uint8_t* data, std::size_t size) noexcept {
    asio::error_code ec;
    const std::size_t n = impl_->socket.send_to(asio::buffer(data, size), impl_->to, 0, ec);
    return !ec && n == size;
}

std::string UdpSocket::address() const {
    const auto a = impl_->to.address();
    return (a.is_v6() ? "[" + a.to_string() + "]" : a.to_string()) + ":" + std::to_string(impl_->to.port());
}

LiveLinkSender::LiveLinkSender(const Endpoint& to, LiveLinkIdentity identity)
    : identity_(std::move(identity)), socket_(to) {
    std::string why;
    if (!identity_.valid(&why)) throw UsageError(why);
    buffer_.resize(live_link_packet_size(identity_));
}

void LiveLinkSender::send(const FaceWeights& w) noexcept {
    count_frame();
    const std::size_t n = write_live_link_packet(w, identity_, buffer_);
    count_datagram(n > 0 && socket_.send(buffer_.data(), n), n);
}

std::string LiveLinkSender::describe() const { return "live-link " + socket_.address(); }

OscSender::OscSender(const Endpoint& to, bool bundle, std::string prefix)
    : encoder_(std::move(prefix)), bundle_(bundle), socket_(to) {
    buffer_.resize(bundle_ ? encoder_.bundle_size() : encoder_.max_message_size());
}

void OscSender::send(const FaceWeights& w) noexcept {
    count_frame();
    if (bundle_) {
        const std::size_t n = encoder_.bundle(w, buffer_);
        count_datagram(n > 0 && socket_.send(buffer_.data(), n), n);
        return;
    }
    for (int k = 0; k < kOscMessagesPerFrame; ++k) {
        const std::size_t n = encoder_.message(w, k, buffer_);
        count_datagram(n > 0 && socket_.send(buffer_.data(), n), n);
    }
}

std::string OscSender::describe() const { return std::string("osc ") + socket_.address() + (bundle_ ? " (bundles)" : " (messages)"); }

}  // namespace mofrag::stream
