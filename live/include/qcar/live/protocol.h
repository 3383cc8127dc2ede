#pragma once
// The Foxglove WebSocket protocol (foxglove.websocket.v1), the server side:
// the JSON messages qcar-live sends, the binary frame headers, and the
// client's JSON requests parsed and checked. Formats only (no sockets).
//
// Server -> client: serverInfo, advertise, status (text); message data
// (opcode 0x01: u32 subscription id, u64 timestamp [ns], payload) and time
// (opcode 0x02: u64 timestamp [ns]), little endian (binary).
// Client -> server: subscribe, unsubscribe (text). Anything else is answered
// with an error status naming what was wrong; the connection stays open.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace qcar::live {

inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";

enum class StatusLevel { Info = 0, Warning = 1, Error = 2 };

/// One advertised channel (one DDS topic).
struct Channel {
  std::uint32_t id = 0;
  std::string topic;                      ///< "qcar/measurement"
  std::string encoding = "cdr";           ///< message encoding
  std::string schema_name;                ///< "qcar::msg::Measurement"
  std::string schema;                     ///< the IDL text
  std::string schema_encoding = "omgidl";
  int priority = 0;                       ///< send-queue level (higher: sent first, dropped last)
};

std::string server_info_json(const std::string& name, const std::vector<std::string>& capabilities,
                             const std::map<std::string, std::string>& metadata, const std::string& session_id);
std::string advertise_json(const std::vector<Channel>& channels);
std::string status_json(StatusLevel level, const std::string& message, const std::string& id = {});

/// The 13-byte header of a message data frame (the payload follows).
std::string message_header(std::uint32_t subscription, std::uint64_t timestamp_ns);
/// A whole time frame (9 bytes).
std::string time_frame(std::uint64_t timestamp_ns);

/// A client request that could not be understood: the text of the error status.
class ProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Subscribe {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> subscriptions;  ///< (subscription id, channel id)
};
struct Unsubscribe {
  std::vector<std::uint32_t> ids;
};
/// A known op of the protocol that this server does not offer (its capability is not advertised).
struct Unsupported {
  std::string op;
};
using Request = std::variant<Subscribe, Unsubscribe, Unsupported>;

/// Parses one text message from a client. Throws ProtocolError naming what
/// is wrong: not JSON, not an object, no "op", an unknown op, a missing or
/// mistyped field, an id out of the u32 range.
Request parse_request(const std::string& text);

}  // namespace qcar::live
