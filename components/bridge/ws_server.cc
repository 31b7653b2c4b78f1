// C++17 (websocketpp 0.8.2; components/bridge/CMakeLists.txt). See ws_server.h.
#include "bridge/ws_server.h"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>
#include <vector>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

namespace nrmc::bridge {
namespace {
using Server = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;
constexpr size_t kMaxClientMessageBytes = 1 << 20;  // a client's messages are small JSON (subscribe, ...)
constexpr long kCloseTimeoutMs = 2000;
}  // namespace

struct WsServer::Impl {
  asio::io_context io;
  Server server;
  Handlers handlers;
  std::map<ConnId, Hdl> by_id;
  std::map<Hdl, ConnId, std::owner_less<Hdl>> by_hdl;
  ConnId next_id = 1;
  bool stopping = false;

  Server::connection_ptr Conn(ConnId id) const {
    const auto it = by_id.find(id);
    if (it == by_id.end()) return nullptr;
    websocketpp::lib::error_code ec;
    Server::connection_ptr c = const_cast<Server&>(server).get_con_from_hdl(it->second, ec);
    return ec ? nullptr : c;
  }

  void Gone(Hdl hdl) {
    const auto it = by_hdl.find(hdl);
    if (it == by_hdl.end()) return;
    const ConnId id = it->second;
    by_hdl.erase(it);
    by_id.erase(id);
    if (handlers.on_close) handlers.on_close(id);
    if (stopping && by_id.empty()) io.stop();
  }

  // A handler must not take the server down: what it throws closes that connection.
  template <typename F>
  void Guarded(Hdl hdl, F&& f) {
    try {
      f();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "nrmc-bridge: closing a connection: %s\n", e.what());
      websocketpp::lib::error_code ec;
      server.close(hdl, websocketpp::close::status::internal_endpoint_error, "internal error", ec);
    }
  }
};

WsServer::WsServer() : impl_(std::make_unique<Impl>()) {}
WsServer::~WsServer() = default;

std::string WsServer::Listen(const std::string& host, uint16_t port, size_t max_connections, Handlers handlers) {
  Impl& m = *impl_;
  m.handlers = std::move(handlers);
  websocketpp::lib::error_code ec;
  m.server.clear_access_channels(websocketpp::log::alevel::all);
  m.server.clear_error_channels(websocketpp::log::elevel::all);
  m.server.init_asio(&m.io, ec);
  if (ec) return "asio: " + ec.message();
  m.server.set_reuse_addr(true);
  m.server.set_max_message_size(kMaxClientMessageBytes);
  m.server.set_close_handshake_timeout(kCloseTimeoutMs);
  m.server.set_validate_handler([&m, max_connections](Hdl hdl) {
    websocketpp::lib::error_code e;
    Server::connection_ptr c = m.server.get_con_from_hdl(hdl, e);
    if (e) return false;
    if (m.by_id.size() >= max_connections) {
      c->set_status(websocketpp::http::status_code::service_unavailable);
      c->set_body("nrmc-bridge serves " + std::to_string(max_connections) + " clients at most\n");
      return false;
    }
    const std::vector<std::string>& offered = c->get_requested_subprotocols();
    if (std::find(offered.begin(), offered.end(), kSubprotocol) == offered.end()) {
      c->set_status(websocketpp::http::status_code::bad_request);
      c->set_body(std::string("nrmc-bridge speaks the WebSocket subprotocol ") + kSubprotocol + " only\n");
      return false;
    }
    c->select_subprotocol(kSubprotocol, e);
    return !e;
  });
  m.server.set_open_handler([&m](Hdl hdl) {
    m.Guarded(hdl, [&] {
      const ConnId id = m.next_id++;
      m.by_id[id] = hdl;
      m.by_hdl[hdl] = id;
      if (m.stopping) {
        websocketpp::lib::error_code e;
        m.server.close(hdl, websocketpp::close::status::going_away, "nrmc-bridge stopping", e);
        return;
      }
      if (m.handlers.on_open) m.handlers.on_open(id);
    });
  });
  m.server.set_close_handler([&m](Hdl hdl) { m.Gone(hdl); });
  m.server.set_fail_handler([&m](Hdl hdl) { m.Gone(hdl); });
  m.server.set_message_handler([&m](Hdl hdl, Server::message_ptr msg) {
    m.Guarded(hdl, [&] {
      const auto it = m.by_hdl.find(hdl);
      if (it == m.by_hdl.end()) return;
      const std::string& payload = msg->get_payload();
      if (msg->get_opcode() == websocketpp::frame::opcode::text) {
        if (m.handlers.on_text) m.handlers.on_text(it->second, payload);
      } else if (m.handlers.on_binary) {
        m.handlers.on_binary(it->second, payload);
      }
    });
  });
  const asio::ip::address address = asio::ip::make_address(host, ec);
  if (ec) return "--listen " + host + ": not an IP address (" + ec.message() + ")";
  m.server.listen(asio::ip::tcp::endpoint(address, port), ec);
  if (ec) return "listen on " + host + ":" + std::to_string(port) + ": " + ec.message();
  m.server.start_accept(ec);
  if (ec) return "accept on " + host + ":" + std::to_string(port) + ": " + ec.message();
  return "";
}

uint16_t WsServer::port() const {
  websocketpp::lib::error_code ec;
  const asio::ip::tcp::endpoint ep = impl_->server.get_local_endpoint(ec);
  return ec ? 0 : ep.port();
}

void WsServer::Run() {
  for (;;) {
    try {
      impl_->server.run();
      return;
    } catch (const std::exception& e) {  // a handler's exception escaped: report it and go on serving
      std::fprintf(stderr, "nrmc-bridge: server loop: %s\n", e.what());
    }
  }
}

void WsServer::Stop() {
  Post([this] {
    Impl& m = *impl_;
    if (m.stopping) return;
    m.stopping = true;
    websocketpp::lib::error_code ec;
    m.server.stop_listening(ec);
    if (m.by_id.empty()) {
      m.io.stop();
      return;
    }
    for (const auto& [id, hdl] : m.by_id)
      m.server.close(hdl, websocketpp::close::status::going_away, "nrmc-bridge stopping", ec);
    After(static_cast<int>(kCloseTimeoutMs), [this] { impl_->io.stop(); });  // clients that do not answer
  });
}

void WsServer::Post(std::function<void()> f) { asio::post(impl_->io, std::move(f)); }

void WsServer::After(int ms, std::function<void()> f) {
  auto timer = std::make_shared<asio::steady_timer>(impl_->io, std::chrono::milliseconds(ms));
  timer->async_wait([timer, f = std::move(f)](const asio::error_code& ec) {
    if (!ec) f();
  });
}

bool WsServer::Send(ConnId id, const std::string& data, bool binary) {
  const auto it = impl_->by_id.find(id);
  if (it == impl_->by_id.end()) return false;
  websocketpp::lib::error_code ec;
  impl_->server.send(it->second, data, binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text,
                     ec);
  return !ec;
}

size_t WsServer::Buffered(ConnId id) const {
  Server::connection_ptr c = impl_->Conn(id);
  return c ? c->get_buffered_amount() : 0;
}

void WsServer::Close(ConnId id, const std::string& reason) {
  const auto it = impl_->by_id.find(id);
  if (it == impl_->by_id.end()) return;
  websocketpp::lib::error_code ec;
  impl_->server.close(it->second, websocketpp::close::status::policy_violation, reason, ec);
}

}  // namespace nrmc::bridge
