#include "server/metrics_registry.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "absl/strings/str_cat.h"

namespace motionprior::server {

std::string FormatMetricValue(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "+Inf" : "-Inf";
  if (value == std::floor(value) && std::fabs(value) < 1e15) return absl::StrCat(static_cast<int64_t>(value));
  // The shortest of %.15g .. %.17g that reads back as the same double.
  char text[32];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(text, sizeof(text), "%.*g", digits, value);
    if (std::strtod(text, nullptr) == value) break;
  }
  return text;
}

std::string EscapeLabelValue(const std::string& value) {
  std::string out;
  out.reserve(value.size());
  for (const char c : value) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

MetricFamily::MetricFamily(std::string name, std::string help, std::vector<std::string> label_names)
    : name_(std::move(name)), help_(std::move(help)), label_names_(std::move(label_names)) {}

void MetricFamily::Header(const char* type, std::string* out) const {
  absl::StrAppend(out, "# HELP ", name_, " ", help_, "\n# TYPE ", name_, " ", type, "\n");
}

std::string MetricFamily::Series(const std::string& name, const LabelValues& values, const std::string& extra) const {
  if (label_names_.empty() && extra.empty()) return name;
  std::string out = name + "{";
  for (size_t i = 0; i < label_names_.size(); ++i) {
    absl::StrAppend(&out, i == 0 ? "" : ",", label_names_[i], "=\"", EscapeLabelValue(values[i]), "\"");
  }
  if (!extra.empty()) absl::StrAppend(&out, label_names_.empty() ? "" : ",", extra);
  return out + "}";
}

void MetricFamily::CheckArity(const LabelValues& values) const {
  // A programming error, not input: every call site passes literal labels.
  if (values.size() != label_names_.size()) {
    throw std::logic_error(absl::StrCat("metric ", name_, ": ", values.size(), " label values for ",
                                        label_names_.size(), " labels"));
  }
}

void ScalarFamily::Update(const LabelValues& values, const std::function<void(double*)>& update) {
  CheckArity(values);
  std::lock_guard<std::mutex> lock(mutex_);
  update(&values_[values]);
}

double ScalarFamily::Value(const LabelValues& values) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = values_.find(values);
  return it == values_.end() ? 0.0 : it->second;
}

void ScalarFamily::Render(std::string* out) const {
  Header(type_, out);
  std::lock_guard<std::mutex> lock(mutex_);
  // A family without labels always has its one sample, 0 before any update.
  if (values_.empty() && label_names_.empty()) absl::StrAppend(out, name_, " 0\n");
  for (const auto& [labels, value] : values_) {
    absl::StrAppend(out, Series(name_, labels), " ", FormatMetricValue(value), "\n");
  }
}

HistogramFamily::HistogramFamily(std::string name, std::string help, std::vector<std::string> label_names,
                                 std::vector<double> bounds)
    : MetricFamily(std::move(name), std::move(help), std::move(label_names)), bounds_(std::move(bounds)) {}

void HistogramFamily::Observe(const LabelValues& values, double value) {
  CheckArity(values);
  size_t bucket = 0;
  while (bucket < bounds_.size() && value > bounds_[bucket]) ++bucket;
  std::lock_guard<std::mutex> lock(mutex_);
  Buckets& series = series_[values];
  if (series.buckets.empty()) series.buckets.assign(bounds_.size() + 1, 0);
  ++series.buckets[bucket];
  series.sum += value;
  ++series.count;
}

uint64_t HistogramFamily::Count(const LabelValues& values) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = series_.find(values);
  return it == series_.end() ? 0 : it->second.count;
}

void HistogramFamily::Render(std::string* out) const {
  Header("histogram", out);
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [labels, series] : series_) {
    uint64_t cumulative = 0;
    for (size_t i = 0; i <= bounds_.size(); ++i) {
      cumulative += series.buckets[i];
      const std::string le = i < bounds_.size() ? FormatMetricValue(bounds_[i]) : "+Inf";
      absl::StrAppend(out, Series(name_ + "_bucket", labels, absl::StrCat("le=\"", le, "\"")), " ", cumulative, "\n");
    }
    absl::StrAppend(out, Series(name_ + "_sum", labels), " ", FormatMetricValue(series.sum), "\n");
    absl::StrAppend(out, Series(name_ + "_count", labels), " ", series.count, "\n");
  }
}

CallbackFamily::CallbackFamily(std::string name, std::string help, std::vector<std::string> label_names,
                               const char* type, Read read)
    : MetricFamily(std::move(name), std::move(help), std::move(label_names)), type_(type), read_(std::move(read)) {}

void CallbackFamily::Render(std::string* out) const {
  Header(type_, out);
  for (const auto& [labels, value] : read_()) {
    CheckArity(labels);
    absl::StrAppend(out, Series(name_, labels), " ", FormatMetricValue(value), "\n");
  }
}

void MetricsRegistry::AddFamily(std::unique_ptr<MetricFamily> family) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& existing : families_) {
    if (existing->name() == family->name()) throw std::logic_error("metric " + family->name() + " registered twice");
  }
  families_.push_back(std::move(family));
}

template <typename Family, typename... Args>
Family* MetricsRegistry::Add(Args&&... args) {
  auto family = std::make_unique<Family>(std::forward<Args>(args)...);
  Family* raw = family.get();
  AddFamily(std::move(family));
  return raw;
}

CounterFamily* MetricsRegistry::AddCounter(std::string name, std::string help, std::vector<std::string> label_names) {
  return Add<CounterFamily>(std::move(name), std::move(help), std::move(label_names));
}

GaugeFamily* MetricsRegistry::AddGauge(std::string name, std::string help, std::vector<std::string> label_names) {
  return Add<GaugeFamily>(std::move(name), std::move(help), std::move(label_names));
}

HistogramFamily* MetricsRegistry::AddHistogram(std::string name, std::string help,
                                               std::vector<std::string> label_names, std::vector<double> bounds) {
  return Add<HistogramFamily>(std::move(name), std::move(help), std::move(label_names), std::move(bounds));
}

void MetricsRegistry::AddCallback(std::string name, std::string help, std::vector<std::string> label_names,
                                  const char* type, CallbackFamily::Read read) {
  Add<CallbackFamily>(std::move(name), std::move(help), std::move(label_names), type, std::move(read));
}

std::string MetricsRegistry::Render() const {
  std::string out;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& family : families_) family->Render(&out);
  return out;
}

}  // namespace motionprior::server
