#include "qcar/live/protocol.h"

#include <algorithm>
#include <limits>

#include <nlohmann/json.hpp>

namespace qcar::live {

using nlohmann::json;

std::string server_info_json(const std::string& name, const std::vector<std::string>& capabilities,
                             const std::map<std::string, std::string>& metadata, const std::string& session_id) {
  json j = {{"op", "serverInfo"},
            {"name", name},
            {"capabilities", capabilities},
            {"supportedEncodings", json::array()},
            {"metadata", metadata},
            {"sessionId", session_id}};
  return j.dump();
}

std::string advertise_json(const std::vector<Channel>& channels) {
  json list = json::array();
  for (const auto& c : channels)
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", c.encoding},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", c.schema_encoding}});
  return json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string status_json(StatusLevel level, const std::string& message, const std::string& id) {
  json j = {{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}};
  if (!id.empty()) j["id"] = id;
  // A client's text may be quoted back in a message: invalid UTF-8 is replaced, not thrown on.
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

namespace {

void put_le(std::string& s, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::uint32_t u32_field(const json& o, const char* key, const std::string& where) {
  if (!o.contains(key)) throw ProtocolError(where + ": missing \"" + key + "\"");
  const auto& v = o.at(key);
  if (!v.is_number_integer()) throw ProtocolError(where + ": \"" + key + "\" must be an integer");
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > std::numeric_limits<std::uint32_t>::max())
      throw ProtocolError(where + ": \"" + key + "\" " + std::to_string(u) + " is out of range (0..4294967295)");
    return static_cast<std::uint32_t>(u);
  }
  const auto i = v.get<std::int64_t>();
  if (i < 0 || i > static_cast<std::int64_t>(std::numeric_limits<std::uint32_t>::max()))
    throw ProtocolError(where + ": \"" + key + "\" " + std::to_string(i) + " is out of range (0..4294967295)");
  return static_cast<std::uint32_t>(i);
}

}  // namespace

std::string message_header(std::uint32_t subscription, std::uint64_t timestamp_ns) {
  std::string s;
  s.reserve(13);
  s.push_back(static_cast<char>(0x01));
  put_le(s, subscription, 4);
  put_le(s, timestamp_ns, 8);
  return s;
}

std::string time_frame(std::uint64_t timestamp_ns) {
  std::string s;
  s.reserve(9);
  s.push_back(static_cast<char>(0x02));
  put_le(s, timestamp_ns, 8);
  return s;
}

Request parse_request(const std::string& text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw ProtocolError(std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object()) throw ProtocolError("a request must be a JSON object with an \"op\"");
  if (!j.contains("op") || !j["op"].is_string()) throw ProtocolError("a request needs a string \"op\"");
  const std::string op = j["op"].get<std::string>();
  if (op == "subscribe") {
    if (!j.contains("subscriptions") || !j["subscriptions"].is_array())
      throw ProtocolError("subscribe: \"subscriptions\" must be an array");
    Subscribe s;
    for (const auto& e : j["subscriptions"]) {
      if (!e.is_object()) throw ProtocolError("subscribe: each subscription must be an object {id, channelId}");
      s.subscriptions.emplace_back(u32_field(e, "id", "subscribe"), u32_field(e, "channelId", "subscribe"));
    }
    return s;
  }
  if (op == "unsubscribe") {
    if (!j.contains("subscriptionIds") || !j["subscriptionIds"].is_array())
      throw ProtocolError("unsubscribe: \"subscriptionIds\" must be an array");
    Unsubscribe u;
    for (const auto& e : j["subscriptionIds"]) {
      json w = {{"id", e}};
      u.ids.push_back(u32_field(w, "id", "unsubscribe"));
    }
    return u;
  }
  // The protocol's other client ops, none of whose capabilities this server advertises.
  static const char* const known[] = {"advertise",          "unadvertise",
                                      "getParameters",      "setParameters",
                                      "subscribeParameterUpdates", "unsubscribeParameterUpdates",
                                      "subscribeConnectionGraph",  "unsubscribeConnectionGraph",
                                      "fetchAsset"};
  if (std::find(std::begin(known), std::end(known), op) != std::end(known)) return Unsupported{op};
  throw ProtocolError("unknown op \"" + op + "\"");
}

}  // namespace qcar::live
