// File: metrics_http_server.h
//
// The Prometheus scrape endpoint: a deliberately small HTTP/1.1 server on its
// own thread that answers GET /metrics (and GET /, for a person with curl)
// with a page rendered at request time; 404 for other paths, 405 for other
// methods, 400 for what is not HTTP. One connection at a time, each closed
// after its answer: scrapes come every few seconds from one or two
// Prometheus servers, and a client that sends nothing is dropped after
// `io_timeout_s`, so no caller can hold it for long. It never touches the
// gRPC port.
#ifndef MOTIONPRIOR_SERVER_METRICS_HTTP_SERVER_H_
#define MOTIONPRIOR_SERVER_METRICS_HTTP_SERVER_H_

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"

namespace motionprior::server {

struct MetricsHttpOptions {
  // host:port ("127.0.0.1:9090", "[::1]:9090", "0.0.0.0:9090"); port 0 picks one.
  std::string address;
  // Seconds a connection may take to send its request or read the answer.
  double io_timeout_s = 2.0;
};

class MetricsHttpServer {
 public:
  // Listens at once and serves `render()` until destroyed.
  static absl::StatusOr<std::unique_ptr<MetricsHttpServer>> Start(const MetricsHttpOptions& options,
                                                                  std::function<std::string()> render);
  ~MetricsHttpServer();  // Stops the thread and closes the socket.
  MetricsHttpServer(const MetricsHttpServer&) = delete;
  MetricsHttpServer& operator=(const MetricsHttpServer&) = delete;

  int port() const { return port_; }

 private:
  MetricsHttpServer(int listen_fd, int wake_fd, int port, double io_timeout_s, std::function<std::string()> render);
  void Loop();
  void Serve(int fd) const;

  const int listen_fd_;
  const int wake_fd_;  // an eventfd: written by the destructor to end Loop
  const int port_;
  const double io_timeout_s_;
  const std::function<std::string()> render_;
  std::thread thread_;
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_METRICS_HTTP_SERVER_H_
