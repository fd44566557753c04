#pragma once
// A puppet's face sent over UDP to a character engine, one frame at a time: Live Link Face
// packets (Unreal's Live Link, the Live Link Face importers of Unity and Blender) and OSC
// (TouchDesigner, Max, Unity/Blender OSC add-ons). Fed by `mofrag stream` from a take of
// weights or per frame from a live solver.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/arkit.h"
#include "stream/live_link_packet.h"
#include "stream/osc.h"

namespace mofrag::stream {

/// A host and UDP port, as given on the command line ("127.0.0.1:11111", "studio-pc:9000",
/// "[::1]:9000").
struct Endpoint {
    std::string host;
    std::uint16_t port = 0;
};

/// Parses "HOST:PORT" (an IPv6 address in brackets). Throws UsageError naming `option` for a
/// missing host, or a port that is not a number in 1..65535.
Endpoint parse_endpoint(const std::string& text, const std::string& option);

/// What an output has sent so far.
struct SendStats {
    std::int64_t frames = 0;      ///< frames given to send()
    std::int64_t datagrams = 0;   ///< datagrams the system accepted
    std::int64_t bytes = 0;       ///< their bytes
    std::int64_t errors = 0;      ///< datagrams not sent (full socket buffer, network down, …)
};

/// One output to a character engine. send() is called from the frame loop: it never blocks,
/// never allocates and never throws; a datagram the system cannot take at once is dropped and
/// counted as an error.
class FaceOutput {
public:
    virtual ~FaceOutput() = default;
    /// Sends one frame.
    virtual void send(const FaceWeights& w) noexcept = 0;
    /// Counters so far (safe to read from another thread).
    SendStats stats() const noexcept;
    /// "live-link 127.0.0.1:11111", for summaries.
    virtual std::string describe() const = 0;

protected:
    /// Counts one frame and the outcome of its datagrams.
    void count_frame() noexcept { frames_.fetch_add(1, std::memory_order_relaxed); }
    void count_datagram(bool sent, std::size_t bytes) noexcept;

private:
    std::atomic<std::int64_t> frames_{0}, datagrams_{0}, bytes_{0}, errors_{0};
};

/// A non-blocking UDP socket aimed at one endpoint.
class UdpSocket {
public:
    /// Resolves `to` (the first address the resolver gives). Throws mofrag::Error for a host that
    /// does not resolve or when no socket can be opened.
    explicit UdpSocket(const Endpoint& to);
    ~UdpSocket();
    UdpSocket(const UdpSocket&) = delete;
    UdpSocket& operator=(const UdpSocket&) = delete;
    /// Sends one datagram without waiting; false when the system did not take it.
    bool send(const std::uint8_t* data, std::size_t size) noexcept;
    /// The resolved address and port ("127.0.0.1:11111").
    std::string address() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Live Link Face packets, one datagram per frame (Live Link's default port is 11111).
class LiveLinkSender final : public FaceOutput {
public:
    /// Throws UsageError for an invalid identity, Error for an unknown host.
    LiveLinkSender(const Endpoint& to, LiveLinkIdentity identity);
    void send(const FaceWeights& w) noexcept override;
    std::string describe() const override;
    const LiveLinkIdentity& identity() const { return identity_; }

private:
    LiveLinkIdentity identity_;
    UdpSocket socket_;
    std::vector<std::uint8_t> buffer_;
};

/// OSC: one bundle per frame, or each message as its own datagram.
class OscSender final : public FaceOutput {
public:
    /// `prefix` starts every address ("/mofrag"). Throws Error for an unknown host.
    OscSender(const Endpoint& to, bool bundle = true, std::string prefix = "/mofrag");
    void send(const FaceWeights& w) noexcept override;
    std::string describe() const override;
    const OscFaceEncoder& encoder() const { return encoder_; }

private:
    OscFaceEncoder encoder_;
    bool bundle_;
    UdpSocket socket_;
    std::vector<std::uint8_t> buffer_;
};

}  // namespace mofrag::stream
