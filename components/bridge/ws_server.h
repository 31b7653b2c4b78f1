// A WebSocket server for nrmc-bridge: websocketpp over standalone asio, one
// thread (Run), subprotocol foxglove.websocket.v1 only (a handshake that does
// not offer it is refused with 400). This header uses only the standard
// library: websocketpp 0.8.2 compiles as C++17 only, so ws_server.cc is built
// as C++17 and the rest of the bridge (C++20) sees this interface alone.
//
// Threads: Post() and Stop() may be called from any thread; everything else,
// and every handler, runs on the thread inside Run(). Nothing here blocks:
// Send() hands a frame to websocketpp's write queue (Buffered() says how many
// bytes wait there), so a slow client only fills that queue; the caller
// bounds what it hands over (docs/design.md, "Live bridge").
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

namespace nrmc::bridge {

inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";

class WsServer {
 public:
  using ConnId = uint64_t;  // a connection, never reused in one server
  struct Handlers {
    std::function<void(ConnId)> on_open;   // after the handshake
    std::function<void(ConnId)> on_close;  // closed or failed; the id is gone afterwards
    std::function<void(ConnId, std::string_view)> on_text;
    std::function<void(ConnId, std::string_view)> on_binary;
  };

  WsServer();
  ~WsServer();
  WsServer(const WsServer&) = delete;
  WsServer& operator=(const WsServer&) = delete;

  // Binds host:port (port 0: a free one, see port()) and starts accepting, at
  // most `max_connections` at once (a handshake beyond is refused with 503).
  // Returns "" or the reason it failed (address, bind).
  std::string Listen(const std::string& host, uint16_t port, size_t max_connections, Handlers handlers);
  // The bound port (after Listen).
  uint16_t port() const;
  // Serves until Stop(); returns once every connection is closed (a client
  // that does not answer the close is dropped after 2 s).
  void Run();
  // Stops accepting and closes every connection (1001 going away). Any thread.
  void Stop();
  // Runs `f` on the server thread. Any thread.
  void Post(std::function<void()> f);
  // Runs `f` on the server thread after `ms` milliseconds.
  void After(int ms, std::function<void()> f);
  // Queues one message (binary or text). False when the connection is gone or refused it.
  bool Send(ConnId id, const std::string& data, bool binary);
  // Bytes queued in websocketpp for `id` and not yet written to the socket (0 when gone).
  size_t Buffered(ConnId id) const;
  // Closes `id` with a policy-violation close (1008) and `reason`.
  void Close(ConnId id, const std::string& reason);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nrmc::bridge
