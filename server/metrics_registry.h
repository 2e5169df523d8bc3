// File: metrics_registry.h
//
// Prometheus metrics (counters, gauges, histograms, each a family of label
// combinations) and their text exposition format 0.0.4, what GET /metrics
// answers (metrics_http_server.h). Our own, small: Debian 12 packages no C++
// Prometheus client (prometheus-cpp is not in bookworm), and the server
// needs only this much.
//
//   MetricsRegistry registry;
//   CounterFamily* calls = registry.AddCounter("rpc_total", "RPCs handled.", {"method", "code"});
//   calls->Increment({"Decode", "OK"});
//   std::string page = registry.Render();
//
// Families are added at start-up and live as long as the registry; updates
// are thread-safe. Gauges whose value lives elsewhere (queue lengths, memory)
// are read at scrape time through AddCallback.
#ifndef MOTIONPRIOR_SERVER_METRICS_REGISTRY_H_
#define MOTIONPRIOR_SERVER_METRICS_REGISTRY_H_

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace motionprior::server {

using LabelValues = std::vector<std::string>;

// One metric name, its help text and label names; the values per label set.
class MetricFamily {
 public:
  MetricFamily(std::string name, std::string help, std::vector<std::string> label_names);
  virtual ~MetricFamily() = default;
  const std::string& name() const { return name_; }
  // Appends "# HELP", "# TYPE" and every sample.
  virtual void Render(std::string* out) const = 0;

 protected:
  void Header(const char* type, std::string* out) const;
  // `name{a="x",b="y"}` with `extra` (e.g. le="0.5") after the family's labels.
  std::string Series(const std::string& name, const LabelValues& values, const std::string& extra = "") const;
  void CheckArity(const LabelValues& values) const;

  const std::string name_;
  const std::string help_;
  const std::vector<std::string> label_names_;
  mutable std::mutex mutex_;
};

// One number per label set: what counters and gauges share.
class ScalarFamily : public MetricFamily {
 public:
  ScalarFamily(std::string name, std::string help, std::vector<std::string> label_names, const char* type)
      : MetricFamily(std::move(name), std::move(help), std::move(label_names)), type_(type) {}
  double Value(const LabelValues& values) const;  // 0 when never set
  void Render(std::string* out) const override;

 protected:
  void Update(const LabelValues& values, const std::function<void(double*)>& update);

 private:
  const char* const type_;
  std::map<LabelValues, double> values_;  // Guarded by mutex_.
};

class CounterFamily final : public ScalarFamily {
 public:
  CounterFamily(std::string name, std::string help, std::vector<std::string> label_names)
      : ScalarFamily(std::move(name), std::move(help), std::move(label_names), "counter") {}
  void Increment(const LabelValues& values, double by = 1.0) {
    Update(values, [by](double* v) { *v += by; });
  }
};

class GaugeFamily final : public ScalarFamily {
 public:
  GaugeFamily(std::string name, std::string help, std::vector<std::string> label_names)
      : ScalarFamily(std::move(name), std::move(help), std::move(label_names), "gauge") {}
  void Add(const LabelValues& values, double delta) {
    Update(values, [delta](double* v) { *v += delta; });
  }
  void Set(const LabelValues& values, double value) {
    Update(values, [value](double* v) { *v = value; });
  }
};

class HistogramFamily final : public MetricFamily {
 public:
  // `bounds`: the buckets' upper bounds, increasing (+Inf is added).
  HistogramFamily(std::string name, std::string help, std::vector<std::string> label_names,
                  std::vector<double> bounds);
  void Observe(const LabelValues& values, double value);
  uint64_t Count(const LabelValues& values) const;
  void Render(std::string* out) const override;

 private:
  struct Buckets {
    std::vector<uint64_t> buckets;  // per bound, not cumulative; the last is +Inf
    double sum = 0.0;
    uint64_t count = 0;
  };
  const std::vector<double> bounds_;
  std::map<LabelValues, Buckets> series_;  // Guarded by mutex_.
};

// A family whose samples are computed at scrape time.
class CallbackFamily final : public MetricFamily {
 public:
  using Read = std::function<std::vector<std::pair<LabelValues, double>>()>;
  CallbackFamily(std::string name, std::string help, std::vector<std::string> label_names, const char* type,
                 Read read);
  void Render(std::string* out) const override;

 private:
  const char* const type_;
  const Read read_;
};

class MetricsRegistry {
 public:
  CounterFamily* AddCounter(std::string name, std::string help, std::vector<std::string> label_names = {});
  GaugeFamily* AddGauge(std::string name, std::string help, std::vector<std::string> label_names = {});
  HistogramFamily* AddHistogram(std::string name, std::string help, std::vector<std::string> label_names,
                                std::vector<double> bounds);
  // `type`: "gauge" or "counter".
  void AddCallback(std::string name, std::string help, std::vector<std::string> label_names, const char* type,
                   CallbackFamily::Read read);
  // A family of the caller's own making (one Render may write several
  // metrics from a single reading, as the process metrics do).
  void AddFamily(std::unique_ptr<MetricFamily> family);

  // The text exposition format 0.0.4, families in the order they were added.
  std::string Render() const;

 private:
  template <typename Family, typename... Args>
  Family* Add(Args&&... args);

  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<MetricFamily>> families_;  // Guarded by mutex_.
};

// A Prometheus sample value: integers without a decimal point, +Inf, NaN.
std::string FormatMetricValue(double value);
// Label values escaped as the format says: \\, \" and \n.
std::string EscapeLabelValue(const std::string& value);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_METRICS_REGISTRY_H_
