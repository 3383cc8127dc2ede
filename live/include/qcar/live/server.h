#pragma once
// qcar-live's server core: the Foxglove WebSocket protocol and the live page
// on one TCP port (Boost.Beast, one I/O thread).
//
//   live::Server srv(options, channels);   // binds (BindError: port in use, bad address)
//   srv.start();                            // the I/O thread
//   srv.publish(channel, time_ns, bytes);   // any thread: to every subscribed client's queue
//   srv.stop();                             // final status to each client, close, join
//
// HTTP GET / serves options.page; a WebSocket upgrade that asks for the
// subprotocol foxglove.websocket.v1 is a Foxglove client: serverInfo
// (capability "time"), advertise (every channel), then subscribe /
// unsubscribe and binary message frames. Each client has a bounded send
// queue (send_queue.h): publish() never blocks on a client; what does not fit
// is dropped and counted, and the client is told in a warning status at most
// once a second. Bad requests get an error status and the connection stays
// open; a frame over max_frame bytes closes the connection with code 1009
// (message too big).
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "qcar/live/protocol.h"
#include "qcar/live/send_queue.h"

namespace qcar::live {

/// The port cannot be listened on (in use, no such address): bad input.
class BindError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct ServerOptions {
  std::string bind = "127.0.0.1";   ///< address to listen on (0.0.0.0: every interface)
  std::uint16_t port = 8765;        ///< 0: any free port (see Server::port())
  std::string name = "qcar-live";   ///< serverInfo's name
  std::map<std::string, std::string> metadata;  ///< serverInfo's metadata
  std::size_t queue_bytes = 4u << 20;  ///< per client: message frames waiting to be sent
  /// Per client: the kernel's send buffer (SO_SNDBUF). Bounded so that what
  /// waits for a slow client waits in its queue, where the priorities apply and
  /// drops are counted, not in megabytes of socket buffer ahead of a status.
  int socket_buffer = 128 << 10;
  /// Per client: a message frame still queued after this long is dropped
  /// (counted) instead of sent late; <= 0: none is.
  double max_delay_s = 2.0;
  std::size_t max_text = 64u << 10;    ///< a client text message over this: error status
  std::size_t max_frame = 1u << 20;    ///< a client frame over this: connection closed (1009)
  double time_hz = 10;                 ///< time frames per second (the newest sample time)
  double drop_status_s = 1;            ///< at most one drop warning per client per this many seconds
  std::string page;                    ///< HTML served at "/"
};

/// What one client got (and lost), for the server's summary.
struct ClientStats {
  std::uint64_t id = 0;
  std::string peer;                      ///< "127.0.0.1:40112"
  std::uint64_t sent = 0;                ///< message frames sent
  std::uint64_t bytes = 0;               ///< bytes of frames sent (all kinds)
  std::uint64_t errors = 0;              ///< error statuses sent (bad requests)
  std::map<std::string, std::uint64_t> sent_by_topic;
  std::map<std::string, std::uint64_t> dropped;  ///< by topic: send queue full
  double connected_s = 0;                ///< how long it was connected
  bool open = false;
  std::string close_reason;
};

class Server {
 public:
  Server(ServerOptions o, std::vector<Channel> channels);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The port it listens on (the bound one when options.port was 0).
  std::uint16_t port() const;
  const std::vector<Channel>& channels() const;
  void start();
  /// Sends each client a final info status (what it was sent and dropped),
  /// closes the connections (a client that reads nothing is given `grace`
  /// to take it, then cut) and joins the I/O thread.
  void stop(double grace_s = 1.0);

  /// Queues one sample for every client subscribed to `channel` (thread-safe, never blocks).
  void publish(std::uint32_t channel, std::uint64_t time_ns, std::shared_ptr<const Bytes> payload);
  /// Whether any client is subscribed to `channel` now (thread-safe, cheap):
  /// the source serializes no sample nobody would be sent.
  bool wanted(std::uint32_t channel) const;
  /// Samples of `channel` lost before the server (DDS: `lost` by gaps, and
  /// `unmatched` written before its reader matched the writer), reported in
  /// the drop statuses.
  void set_upstream_lost(std::uint32_t channel, std::uint64_t lost, std::uint64_t unmatched = 0);
  /// Every client that connected (open and closed).
  std::vector<ClientStats> clients() const;
  /// Clients connected now.
  std::size_t connected() const;

  struct Impl;  // (public only for the implementation's own helper types)

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace qcar::live
