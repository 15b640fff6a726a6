// Reading a motionstyle server's Prometheus metrics (its --metrics HOST:PORT), for the load
// test's server-side figures and the tests' soak: one HTTP/1.0 GET, no dependency beyond
// the socket API.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace motionstyle {

// The body of GET http://<address>/metrics ("HOST:PORT", a name or an IPv4/IPv6 address).
// UNAVAILABLE naming the address when nothing answers, INTERNAL for a reply that is not
// "200 OK".
absl::StatusOr<std::string> ScrapeMetrics(const std::string& address);

// The value of the unlabelled sample "<name> <value>" in Prometheus text; NaN when absent.
double MetricValue(const std::string& text, const std::string& name);

}  // namespace motionstyle
