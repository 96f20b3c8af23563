// granular-server in process, on an ephemeral port: every endpoint of SPEC section 4 and every
// error it promises. Each test has its own data folder and its own server, started before the
// test and stopped (threads joined) when the fixture goes out of scope. Runs are tiny (60
// grains, 8 D wide, a coarse tilt): each takes well under a second in a release build.
#include <gtest/gtest.h>
#include <httplib.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "app/application.hpp"
#include "app/metrics.hpp"
#include "app/route_helpers.hpp"
#include "bed_fixture.hpp"
#include "http/compression.hpp"
#include "jobs/worker_pool.hpp"
#include "storage/run_store.hpp"
#include "support/bed_documents.hpp"

namespace {

using nlohmann::json;
using namespace std::chrono_literals;

// A run that finishes in a fraction of a second: the service's plumbing, not the physics, so
// the coarse time step of the engine's generic default.
const json kTinyRun = {{"grains", 60},          {"width", 8},
                       {"tilt_rate", 0.05},     {"time_step", 0.02},
                       {"snapshot_every", 0.1}, {"theta_max", 40}};
// A run that takes many seconds (500 000 tilt steps without an avalanche below 10 degrees):
// long enough to be caught running, and cancelled or interrupted by the tests.
const json kSlowRun = {{"grains", 60}, {"width", 8}, {"tilt_rate", 0.00002}, {"theta_max", 10}};

std::filesystem::path fresh_directory() {
  std::random_device device;
  auto dir = std::filesystem::temp_directory_path() /
             ("granular-server-test-" + std::to_string(device()) + std::to_string(device()));
  std::filesystem::create_directories(dir);
  return dir;
}

struct Reply {
  int status = 0;
  std::string body;
  httplib::Headers headers;

  json document() const { return json::parse(body, nullptr, false); }
  std::string header(const std::string& name) const {
    const auto it = headers.find(name);
    return it == headers.end() ? std::string() : it->second;
  }
};

Reply reply_of(const httplib::Result& result) {
  Reply reply;
  if (!result) return reply;  // status 0: no answer
  reply.status = result->status;
  reply.body = result->body;
  reply.headers = result->headers;
  return reply;
}

// A server of its own on a free port and a client for it; stops and cleans up on scope exit.
class TestServer {
 public:
  explicit TestServer(int workers = 1, int queue_limit = 64, std::string token = {},
                      std::optional<std::filesystem::path> dir = std::nullopt,
                      bool private_reads = false,
                      const std::function<void(nscd::app::ServerConfig&)>& configure = {})
      : dir_(dir ? *dir : fresh_directory()), owns_dir_(!dir) {
    std::filesystem::create_directories(dir_ / "web");
    std::ofstream(dir_ / "web" / "index.html") << "<!doctype html><title>granular</title>";
    std::ofstream(dir_ / "secret.txt") << "do not serve";
    config_.port = 0;
    config_.data_dir = dir_ / "data";
    config_.web_dir = dir_ / "web";
    config_.workers = workers;
    config_.queue_limit = queue_limit;
    config_.token = std::move(token);
    config_.private_reads = private_reads;
    config_.http_threads = 4;
    config_.progress_interval = 100ms;
    if (configure) configure(config_);
    app_ = std::make_unique<nscd::app::Application>(config_);
    const nscd::Status started = app_->start();
    EXPECT_TRUE(started.ok()) << started.to_string();
    client_ = std::make_unique<httplib::Client>("127.0.0.1", app_->port());
    client_->set_connection_timeout(5);
    client_->set_read_timeout(30);
  }
  ~TestServer() {
    client_.reset();
    app_->stop();
    app_.reset();
    std::error_code error;
    if (owns_dir_) std::filesystem::remove_all(dir_, error);
  }

  nscd::app::Application& app() { return *app_; }
  const std::filesystem::path& dir() const { return dir_; }
  httplib::Client& client() { return *client_; }
  int port() const { return app_->port(); }

  Reply get(const std::string& path, const httplib::Headers& headers = {}) {
    return reply_of(client_->Get(path.c_str(), headers));
  }
  Reply post(const std::string& path, const std::string& body,
             const std::string& type = "application/json", const httplib::Headers& headers = {}) {
    return reply_of(client_->Post(path.c_str(), headers, body, type.c_str()));
  }
  Reply del(const std::string& path, const httplib::Headers& headers = {}) {
    return reply_of(client_->Delete(path.c_str(), headers));
  }

  // POST /runs that must be accepted; returns the id.
  std::string create(const json& params, const httplib::Headers& headers = {}) {
    const Reply reply = post("/runs", params.dump(), "application/json", headers);
    EXPECT_EQ(reply.status, 202) << reply.body;
    return reply.document().value("id", std::string());
  }

  // Polls GET /runs/{id} until `done` holds for it, at most `timeout`.
  json wait_for(const std::string& id, const std::function<bool(const json&)>& done,
                std::chrono::seconds timeout = 60s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    json run;
    while (std::chrono::steady_clock::now() < deadline) {
      run = get("/runs/" + id).document();
      if (done(run)) return run;
      std::this_thread::sleep_for(20ms);
    }
    ADD_FAILURE() << "timed out waiting on run " << id << ": " << run.dump();
    return run;
  }
  json wait_finished(const std::string& id) {
    return wait_for(id, [](const json& run) {
      const std::string status = run.value("status", "");
      return status == "succeeded" || status == "failed" || status == "cancelled";
    });
  }

 private:
  std::filesystem::path dir_;
  bool owns_dir_;
  nscd::app::ServerConfig config_;
  std::unique_ptr<nscd::app::Application> app_;
  std::unique_ptr<httplib::Client> client_;
};

// A socket connected to the server on the loopback, its reads timing out after
// `timeout_seconds`; -1 when it cannot connect.
int connect_to_server(int port, int timeout_seconds) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval timeout{timeout_seconds, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Sends `request` as is on a new connection and returns what comes back until the response's
// headers and Content-Length bytes of body have arrived (or 5 s have passed).
std::string raw_exchange(int port, const std::string& request) {
  const int fd = connect_to_server(port, 5);
  if (fd < 0) return {};
  std::string response;
  if (::send(fd, request.data(), request.size(), MSG_NOSIGNAL) ==
      static_cast<ssize_t>(request.size())) {
    char buffer[4096];
    for (;;) {
      const ssize_t got = ::recv(fd, buffer, sizeof buffer, 0);
      if (got <= 0) break;
      response.append(buffer, static_cast<std::size_t>(got));
      const std::size_t end = response.find("\r\n\r\n");
      if (end == std::string::npos) continue;
      const std::size_t length_at = response.find("Content-Length: ");
      const std::size_t length = length_at < end ? std::stoul(response.substr(length_at + 16)) : 0;
      if (response.size() >= end + 4 + length) break;
    }
  }
  ::close(fd);
  return response;
}

// What came back on one connection that sent `first`, waited `pause`, then sent `second`, read
// until the server closed it or for 3 s.
struct TwoPartSession {
  std::string received;
  bool closed_by_server = false;  ///< an end of stream or a reset, not the 3 s
};

TwoPartSession raw_session_in_two_parts(int port, const std::string& first,
                                        std::chrono::milliseconds pause,
                                        const std::string& second) {
  TwoPartSession session;
  const int fd = connect_to_server(port, 3);
  if (fd < 0) return session;
  if (::send(fd, first.data(), first.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(first.size())) {
    std::this_thread::sleep_for(pause);
    // May fail: a server that closed the connection meanwhile resets it.
    (void)::send(fd, second.data(), second.size(), MSG_NOSIGNAL);
    char buffer[4096];
    for (;;) {
      const ssize_t got = ::recv(fd, buffer, sizeof buffer, 0);
      if (got > 0) {
        session.received.append(buffer, static_cast<std::size_t>(got));
        continue;
      }
      session.closed_by_server = got == 0 || errno == ECONNRESET;
      break;
    }
  }
  ::close(fd);
  return session;
}

// How many responses `received` holds, one after the other, each framed by its Content-Length;
// what follows the last complete one (a partial response, other bytes) counts as one more.
std::size_t count_responses(const std::string& received) {
  std::size_t count = 0;
  std::size_t at = 0;
  while (at < received.size()) {
    ++count;
    const std::size_t end = received.find("\r\n\r\n", at);
    if (end == std::string::npos) break;
    const std::size_t length_at = received.find("Content-Length: ", at);
    const std::size_t length =
        length_at < end ? std::stoul(received.substr(length_at + 16, 20)) : 0;
    at = end + 4 + length;
  }
  return count;
}

bool is_problem(const Reply& reply, int status) {
  const json doc = reply.document();
  return reply.status == status && reply.header("Content-Type") == "application/problem+json" &&
         doc.is_object() && doc.value("status", 0) == status && doc.contains("title") &&
         doc.contains("detail") && doc.contains("type") && doc["errors"].is_array();
}

// The fields named by a validation problem.
std::set<std::string> problem_fields(const Reply& reply) {
  std::set<std::string> fields;
  for (const json& error : reply.document().value("errors", json::array())) {
    fields.insert(error.value("field", ""));
  }
  return fields;
}

// "2026-05-01T12:34:56.789Z" (no std::regex: GCC 12 warns falsely inside it under ASan).
bool is_rfc3339_utc(const json& value) {
  if (!value.is_string()) return false;
  const std::string text = value.get<std::string>();
  const std::string shape = "dddd-dd-ddTdd:dd:dd.dddZ";
  if (text.size() != shape.size()) return false;
  for (std::size_t i = 0; i < shape.size(); ++i) {
    const bool ok = shape[i] == 'd' ? std::isdigit(static_cast<unsigned char>(text[i])) != 0
                                    : text[i] == shape[i];
    if (!ok) return false;
  }
  return true;
}

bool is_hex_id(const std::string& id) {
  return id.size() == 16 && std::all_of(id.begin(), id.end(), [](char c) {
           return std::isdigit(static_cast<unsigned char>(c)) || (c >= 'a' && c <= 'f');
         });
}

TEST(Server, HealthzAnswersOk) {
  TestServer server;
  const Reply reply = server.get("/healthz");
  ASSERT_EQ(reply.status, 200);
  EXPECT_EQ(reply.header("Content-Type"), "application/json; charset=utf-8");
  const json doc = reply.document();
  EXPECT_EQ(doc["status"], "ok");
  EXPECT_EQ(doc["workers"], 1);
  EXPECT_EQ(doc["runs"]["queued"], 0);
}

TEST(Server, ParamsServesDefaultsAndSchema) {
  TestServer server(0);
  const json doc = server.get("/params").document();
  EXPECT_EQ(doc["defaults"]["grains"], 8000);
  EXPECT_TRUE(doc["schema"].contains("properties"));
}

TEST(Server, RunGoesFromQueuedToSucceededAndServesItsResults) {
  TestServer server;
  const Reply created = server.post("/runs", kTinyRun.dump());
  ASSERT_EQ(created.status, 202) << created.body;
  const json accepted = created.document();
  const std::string id = accepted["id"];
  EXPECT_TRUE(is_hex_id(id)) << id;
  EXPECT_EQ(created.header("Location"), "/runs/" + id);
  EXPECT_EQ(accepted["params"]["grains"], 60);
  EXPECT_EQ(accepted["params"]["friction"], 0.5);  // a default filled in
  EXPECT_TRUE(accepted["result"].is_null());
  EXPECT_TRUE(accepted["error"].is_null());
  EXPECT_TRUE(is_rfc3339_utc(accepted["created_at"]));

  const json run = server.wait_finished(id);
  ASSERT_EQ(run["status"], "succeeded") << run.dump();
  EXPECT_TRUE(is_rfc3339_utc(run["started_at"]));
  EXPECT_TRUE(is_rfc3339_utc(run["finished_at"]));
  EXPECT_EQ(run["progress"]["phase"], "done");
  EXPECT_EQ(run["progress"]["fraction"], 1.0);
  const json& result = run["result"];
  ASSERT_TRUE(result.is_object());
  EXPECT_TRUE(result["avalanched"].get<bool>());
  EXPECT_GT(result["theta_c"].get<double>(), 5.0);
  EXPECT_GT(result["contacts"].get<int>(), 0);
  EXPECT_GT(result["snapshots"].get<int>(), 0);
  EXPECT_FALSE(result["bed_from_cache"].get<bool>());
  EXPECT_GT(result["wall_seconds"].get<double>(), 0.0);

  // The texture, with a strong ETag that revalidates to 304.
  const Reply texture = server.get("/runs/" + id + "/texture");
  ASSERT_EQ(texture.status, 200);
  const json doc = texture.document();
  EXPECT_EQ(doc["xi"].size(), 101u);
  EXPECT_EQ(doc["p_xi"].size(), 101u);
  EXPECT_EQ(doc["theta_c"], result["theta_c"]);
  const std::string etag = texture.header("ETag");
  ASSERT_FALSE(etag.empty());
  EXPECT_EQ(etag.front(), '"');
  const Reply again = server.get("/runs/" + id + "/texture", {{"If-None-Match", etag}});
  EXPECT_EQ(again.status, 304);
  EXPECT_TRUE(again.body.empty());
  EXPECT_EQ(server.get("/runs/" + id + "/texture", {{"If-None-Match", "\"other\""}}).status, 200);

  // The series, downsampled.
  const json series = server.get("/runs/" + id + "/series").document();
  const json coarse = server.get("/runs/" + id + "/series?every=10").document();
  EXPECT_EQ(coarse["every"], 10);
  EXPECT_GT(series["theta"].size(), coarse["theta"].size());
  EXPECT_EQ(series["theta"].size(), series["mean_eta"].size());
  const Reply bad_every = server.get("/runs/" + id + "/series?every=0");
  EXPECT_TRUE(is_problem(bad_every, 422));
  EXPECT_EQ(problem_fields(bad_every), std::set<std::string>{"every"});

  // A network snapshot from the window, by default from its middle, else the nearest theta.
  const json network = server.get("/runs/" + id + "/network").document();
  ASSERT_TRUE(network.contains("grains")) << network.dump().substr(0, 300);
  EXPECT_GT(network["grains"]["x"].size(), 60u);
  EXPECT_GT(network["contacts"]["a"].size(), 0u);
  const double low = result["window"][0];
  const double high = result["window"][1];
  EXPECT_GE(network["theta"].get<double>(), low - 1e-9);
  EXPECT_LE(network["theta"].get<double>(), high + 1e-9);
  const json last = server.get("/runs/" + id + "/network?theta=1000").document();
  EXPECT_DOUBLE_EQ(last["theta"].get<double>(), network["snapshot_thetas"].back().get<double>());
  EXPECT_TRUE(is_problem(server.get("/runs/" + id + "/network?theta=abc"), 422));

  // The HDF5 file.
  const Reply data = server.get("/runs/" + id + "/data.h5");
  ASSERT_EQ(data.status, 200);
  EXPECT_EQ(data.header("Content-Type"), "application/x-hdf5");
  ASSERT_GT(data.body.size(), 8u);
  EXPECT_EQ(data.body.substr(0, 8), std::string("\x89HDF\r\n\x1a\n", 8));
  const auto file = server.dir() / "data" / "runs" / (id + ".h5");
  EXPECT_EQ(std::filesystem::file_size(file), data.body.size());

  // A second run of the same bed finds it in the cache.
  json other = kTinyRun;
  other["friction"] = 0.6;
  const json second = server.wait_finished(server.create(other));
  EXPECT_EQ(second["status"], "succeeded");
  EXPECT_TRUE(second["result"]["bed_from_cache"].get<bool>());

  // Delete: the run and its file are gone.
  EXPECT_EQ(server.del("/runs/" + id).status, 204);
  EXPECT_FALSE(std::filesystem::exists(file));
  EXPECT_TRUE(is_problem(server.get("/runs/" + id), 404));
  EXPECT_TRUE(is_problem(server.del("/runs/" + id), 404));
}

// The critical contacts of every snapshot, the survey's below the window and the window's,
// as the run stored them and again for another xi; the network labels its contacts by cluster.
TEST(Server, ClustersServeEverySnapshotAndTheNetworkLabelsThem) {
  TestServer server;
  json params = kTinyRun;
  params["survey_every"] = 0.5;
  const std::string id = server.create(params);
  const json run = server.wait_finished(id);
  ASSERT_EQ(run["status"], "succeeded") << run.dump();
  EXPECT_EQ(run["links"]["clusters"], "/runs/" + id + "/clusters");
  const double theta_c = run["result"]["theta_c"];
  const double low = run["result"]["window"][0];

  const Reply reply = server.get("/runs/" + id + "/clusters");
  ASSERT_EQ(reply.status, 200) << reply.body;
  const json doc = reply.document();
  EXPECT_EQ(doc["theta_c"].get<double>(), theta_c);
  EXPECT_EQ(doc["xi"], 0.0);
  const json& thetas = doc["snapshots"]["theta"];
  const json& in_window = doc["snapshots"]["in_window"];
  ASSERT_EQ(in_window.size(), thetas.size());
  // Survey snapshots every 0.5 degree from 0.5 up to the window, then the window's 0.1.
  std::size_t survey_below = 0;
  std::size_t window = 0;
  for (std::size_t k = 0; k < thetas.size(); ++k) {
    if (k > 0) {
      EXPECT_GT(thetas[k].get<double>(), thetas[k - 1].get<double>());
    }
    if (in_window[k].get<bool>()) {
      ++window;
    } else if (thetas[k].get<double>() < low) {
      ++survey_below;
    }
  }
  EXPECT_EQ(survey_below, static_cast<std::size_t>(std::floor((low - 1e-9) / 0.5)));
  EXPECT_EQ(window, run["result"]["snapshots"].get<std::size_t>());
  EXPECT_EQ(run["result"]["survey_snapshots"].get<std::size_t>(), thetas.size() - window);
  EXPECT_EQ(doc["distributions"].size(), thetas.size());
  for (std::size_t k = 0; k < thetas.size(); ++k) {
    const std::int64_t critical = doc["snapshots"]["critical"][k];
    EXPECT_LE(critical, doc["snapshots"]["contacts"][k].get<std::int64_t>());
    EXPECT_LE(doc["snapshots"]["largest_contacts"][k].get<std::int64_t>(), critical);
  }
  EXPECT_EQ(run["result"]["susceptibility_peak"], doc["susceptibility_peak"]);
  EXPECT_EQ(run["result"]["precursor_bursts"], doc["precursors"]);

  // Another xi is analysed again: more contacts count as critical, never fewer.
  const json wide = server.get("/runs/" + id + "/clusters?xi=0.5").document();
  ASSERT_EQ(wide["snapshots"]["critical"].size(), thetas.size()) << wide.dump().substr(0, 300);
  EXPECT_EQ(wide["xi"], 0.5);
  std::int64_t more = 0;
  for (std::size_t k = 0; k < thetas.size(); ++k) {
    const std::int64_t at_zero = doc["snapshots"]["critical"][k];
    const std::int64_t at_half = wide["snapshots"]["critical"][k];
    EXPECT_GE(at_half, at_zero);
    more += at_half - at_zero;
  }
  EXPECT_GT(more, 0);
  // Distributions at chosen slopes only: the snapshots nearest 1 and theta_c.
  const json chosen =
      server.get("/runs/" + id + "/clusters?theta=1," + std::to_string(theta_c)).document();
  ASSERT_EQ(chosen["distributions"].size(), 2u);
  EXPECT_EQ(chosen["distributions"][0]["theta"], 1.0);
  const std::string clusters = "/runs/" + id + "/clusters?";
  for (const char* bad : {"xi=2", "xi=abc", "theta=1,x", "colour=red"}) {
    const Reply refused = server.get(clusters + bad);
    EXPECT_TRUE(is_problem(refused, 422)) << bad;
  }
  EXPECT_EQ(problem_fields(server.get("/runs/" + id + "/clusters?xi=-1")),
            std::set<std::string>{"xi"});

  // Any snapshot's network, a survey one too; its contacts labelled -1 or by cluster, 0 the
  // largest, as the document counts them (at the snapshot with the largest cluster).
  const json early = server.get("/runs/" + id + "/network?theta=1").document();
  EXPECT_EQ(early["theta"], 1.0);
  EXPECT_TRUE(early["survey"].get<bool>());
  EXPECT_EQ(early["snapshot_thetas"].size(), thetas.size());
  std::size_t biggest = 0;
  for (std::size_t k = 0; k < thetas.size(); ++k) {
    if (doc["snapshots"]["largest_contacts"][k] > doc["snapshots"]["largest_contacts"][biggest]) {
      biggest = k;
    }
  }
  ASSERT_GT(doc["snapshots"]["largest_contacts"][biggest].get<int>(), 1);
  const json network =
      server.get("/runs/" + id + "/network?theta=" + thetas[biggest].dump()).document();
  EXPECT_EQ(network["theta"], thetas[biggest]);
  const json& labels = network["contacts"]["cluster"];
  ASSERT_EQ(labels.size(), network["contacts"]["a"].size());
  std::map<int, int> sizes;
  for (const json& label : labels) {
    if (label.get<int>() >= 0) ++sizes[label.get<int>()];
  }
  EXPECT_EQ(static_cast<std::int64_t>(sizes.size()), doc["snapshots"]["clusters"][biggest]);
  EXPECT_EQ(sizes[0], doc["snapshots"]["largest_contacts"][biggest].get<int>());
  EXPECT_TRUE(is_problem(server.get("/runs/" + id + "/network?xi=7"), 422));
}

// A run with cycles: the avalanche to its arrest in the result, the run file and
// /runs/{id}/avalanches (JSON with the profiles, CSV without); a run without cycles has none.
TEST(Server, AvalanchesToTheirArrestAreServed) {
  TestServer server;
  json params = kTinyRun;
  params["cycles"] = 1;
  const Reply created = server.post("/runs", params.dump());
  ASSERT_EQ(created.status, 202) << created.body;
  const std::string id = created.document()["id"];
  const json run = server.wait_finished(id);
  ASSERT_EQ(run["status"], "succeeded") << run.dump();
  const json& result = run["result"];
  EXPECT_EQ(result["end"], "cycles");
  ASSERT_EQ(result["avalanches"].size(), 1u);
  EXPECT_FALSE(result["avalanches"][0].contains("profiles"));

  const Reply avalanches = server.get("/runs/" + id + "/avalanches");
  ASSERT_EQ(avalanches.status, 200) << avalanches.body;
  const json doc = avalanches.document();
  EXPECT_EQ(doc["end"], "cycles");
  ASSERT_EQ(doc["avalanches"].size(), 1u);
  const json& first = doc["avalanches"][0];
  EXPECT_EQ(first["theta_start"], result["theta_c"]);
  EXPECT_LT(first["theta_stop"].get<double>(), first["theta_start"].get<double>());
  EXPECT_DOUBLE_EQ(first["hysteresis"].get<double>(),
                   first["theta_start"].get<double>() - first["theta_stop"].get<double>());
  EXPECT_TRUE(first["arrested"].get<bool>());
  EXPECT_EQ(first["peak_profile"]["y"].size(), first["peak_profile"]["vx"].size());
  EXPECT_FALSE(first["peak_profile"]["vx"].empty());

  const Reply csv = server.get("/runs/" + id + "/avalanches?format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(csv.header("Content-Type"), "text/csv; charset=utf-8");
  EXPECT_EQ(csv.body.rfind("index,theta_start,theta_stop,hysteresis,", 0), 0u) << csv.body;
  EXPECT_EQ(std::count(csv.body.begin(), csv.body.end(), '\n'), 2);
  EXPECT_TRUE(is_problem(server.get("/runs/" + id + "/avalanches?format=xml"), 422));

  const std::string single = server.post("/runs", kTinyRun.dump()).document()["id"];
  ASSERT_EQ(server.wait_finished(single)["status"], "succeeded");
  const json none = server.get("/runs/" + single + "/avalanches").document();
  EXPECT_EQ(none["end"], "onset");
  EXPECT_TRUE(none["avalanches"].empty());
}

TEST(Server, BadBodiesAreRefusedWithProblems) {
  TestServer server(0);
  EXPECT_TRUE(is_problem(server.post("/runs", "{\"grains\": "), 400));
  EXPECT_TRUE(is_problem(server.post("/runs", "[1, 2"), 400));

  const Reply unknown = server.post("/runs", R"({"grains": 100, "colour": "red"})");
  EXPECT_TRUE(is_problem(unknown, 422));
  EXPECT_EQ(problem_fields(unknown), std::set<std::string>{"colour"});

  const Reply range = server.post("/runs", R"({"grains": 5, "friction": -1})");
  EXPECT_TRUE(is_problem(range, 422));
  EXPECT_EQ(problem_fields(range), (std::set<std::string>{"grains", "friction"}));

  const Reply not_object = server.post("/runs", "[]");
  EXPECT_TRUE(is_problem(not_object, 422));

  const Reply height = server.post("/runs", R"({"height": 30, "grains": 2000})");
  EXPECT_TRUE(is_problem(height, 422));
  EXPECT_EQ(problem_fields(height), std::set<std::string>{"height"});

  const Reply cycles =
      server.post("/runs", R"({"cycles": 21, "hold_time": -1, "arrest_time_max": 0})");
  EXPECT_TRUE(is_problem(cycles, 422));
  EXPECT_EQ(problem_fields(cycles),
            (std::set<std::string>{"cycles", "hold_time", "arrest_time_max"}));

  // The preparation: an unknown protocol, a parameter of another protocol, one out of range.
  const Reply protocol = server.post("/runs", R"({"preparation": "sandpile"})");
  EXPECT_TRUE(is_problem(protocol, 422));
  EXPECT_EQ(problem_fields(protocol), std::set<std::string>{"preparation"});
  const Reply other = server.post("/runs", R"({"preparation": "deposit", "rain_height": 5})");
  EXPECT_TRUE(is_problem(other, 422));
  EXPECT_EQ(problem_fields(other), std::set<std::string>{"rain_height"});
  const Reply weak = server.post("/runs", R"({"preparation": "rain", "rain_intensity": 0})");
  EXPECT_TRUE(is_problem(weak, 422));
  EXPECT_EQ(problem_fields(weak), std::set<std::string>{"rain_intensity"});

  // curl -d labels JSON as a form: accepted, but the body must be JSON.
  EXPECT_TRUE(
      is_problem(server.post("/runs", "grains=5", "application/x-www-form-urlencoded"), 400));
  EXPECT_TRUE(is_problem(server.post("/runs", "<grains/>", "application/xml"), 415));

  // Oversized: refused before it is read.
  const std::string big = "{\"name\": \"" + std::string(std::size_t{100} * 1024, 'a') + "\"}";
  EXPECT_TRUE(is_problem(server.post("/runs", big), 413));

  // Chunked: refused, since httplib 0.11 would not bound it (sent by hand: an HTTP client
  // may fail writing the rest of a body the server does not read).
  const std::string chunked =
      raw_exchange(server.port(),
                   "POST /runs HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
                   "Transfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n");
  EXPECT_EQ(chunked.substr(0, 12), "HTTP/1.1 411") << chunked;
  EXPECT_NE(chunked.find("application/problem+json"), std::string::npos) << chunked;

  // Nothing was queued by any of these.
  EXPECT_EQ(server.get("/runs").document()["runs"].size(), 0u);
  // An empty body takes every default.
  EXPECT_EQ(server.post("/runs", "").status, 202);
}

// Request smuggling: a refusal that leaves the body unread closes the connection, so bytes that
// arrive after it (in a later TCP segment) are never read as a request of their own. httplib
// 0.11 ignores a response's Connection: close: each of these answered its refusal, then 202 to
// the POST /runs that followed, and queued that run (the GET and the Range as well, before
// they were refused with a close).
// server/src/http/connection_loop.hpp overrides httplib 0.11.4's connection loop for a
// half-closed client's answer and for request smuggling. This test fails on any other httplib:
// then check, with the two tests below and without the override, whether it can go.
TEST(HttpTransport, TheConnectionLoopIsWrittenForHttplib0114) {
  EXPECT_STREQ(CPPHTTPLIB_VERSION, "0.11.4")
      << "httplib is not the version server/src/http/connection_loop.hpp overrides: see whether "
         "Server.AHalfClosedClientGetsItsAnswer and "
         "Server.ARefusalClosesTheConnectionSoWhatFollowsIsNotServed pass without it";
}

// A client that shuts down its write side once its request is sent still reads its answer
// (httplib 0.11 alone dropped most of them: the FIN was taken for a dead peer).
TEST(Server, AHalfClosedClientGetsItsAnswer) {
  TestServer server(0);
  int answered = 0;
  constexpr int kClients = 40;
  for (int i = 0; i < kClients; ++i) {
    const int fd = connect_to_server(server.port(), 5);
    ASSERT_GE(fd, 0);
    const std::string request = "GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n";
    ASSERT_EQ(::send(fd, request.data(), request.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(request.size()));
    ::shutdown(fd, SHUT_WR);
    std::string response;
    char buffer[4096];
    for (ssize_t got = 0; (got = ::recv(fd, buffer, sizeof buffer, 0)) > 0;) {
      response.append(buffer, static_cast<std::size_t>(got));
    }
    ::close(fd);
    if (response.rfind("HTTP/1.1 200", 0) == 0 &&
        response.find("\"status\":\"ok\"") != std::string::npos) {
      ++answered;
    }
  }
  EXPECT_EQ(answered, kClients);
}

TEST(Server, ARefusalClosesTheConnectionSoWhatFollowsIsNotServed) {
  TestServer server(0);  // no worker: a run, if made, stays queued and listed
  const std::string run_body = kTinyRun.dump();
  const std::string smuggled =
      "POST /runs HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
      "Content-Length: " +
      std::to_string(run_body.size()) + "\r\n\r\n" + run_body;
  const std::string post_head =
      "POST /runs HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n";
  const std::string long_path = "/" + std::string(600, 'a');
  const std::vector<std::pair<int, std::string>> refused = {
      {411, post_head + "Transfer-Encoding: chunked\r\n\r\n"},
      {400, post_head + "Content-Length: 2\r\nContent-Length: 2\r\n\r\n"},
      {413, post_head + "Content-Length: 1000000\r\n\r\n"},
      {413, post_head + "Expect: 100-continue\r\nContent-Length: 1000000\r\n\r\n"},
      {414, "POST " + long_path + " HTTP/1.1\r\nHost: localhost\r\nContent-Length: 2\r\n\r\n"},
      // A GET whose body is the POST (httplib reads no body for a GET), and a Range httplib
      // refuses before it reads the body.
      {400, "GET /healthz HTTP/1.1\r\nHost: localhost\r\nContent-Length: " +
                std::to_string(smuggled.size()) + "\r\n\r\n"},
      {416, post_head + "Range: garbage\r\nContent-Length: " + std::to_string(smuggled.size()) +
                "\r\n\r\n"},
  };
  // 50 ms: the rest comes while the server still reads and discards what follows its answer;
  // 200 ms: after it has closed the connection.
  for (const auto pause : {50ms, 200ms}) {
    for (const auto& [status, head] : refused) {
      const std::string what = std::to_string(status) + " after " + std::to_string(pause.count()) +
                               " ms, " + head.substr(0, 60);
      const TwoPartSession session = raw_session_in_two_parts(server.port(), head, pause, smuggled);
      EXPECT_EQ(session.received.substr(0, 12), "HTTP/1.1 " + std::to_string(status))
          << what << "\n"
          << session.received;
      EXPECT_EQ(count_responses(session.received), 1u) << what << "\n" << session.received;
      EXPECT_NE(session.received.find("Connection: close"), std::string::npos) << what;
      EXPECT_TRUE(session.closed_by_server) << what;
    }
  }
  EXPECT_EQ(server.get("/runs").document()["runs"].size(), 0u);
  // The same bytes on a connection of their own do make a run.
  EXPECT_EQ(count_responses(raw_exchange(server.port(), smuggled)), 1u);
  EXPECT_EQ(server.get("/runs").document()["runs"].size(), 1u);
}

TEST(Server, UnknownIdsRoutesAndMethods) {
  TestServer server(0);
  for (const std::string suffix :
       {"", "/texture", "/series", "/network", "/clusters", "/data.h5"}) {
    EXPECT_TRUE(is_problem(server.get("/runs/0123456789abcdef" + suffix), 404)) << suffix;
  }
  EXPECT_TRUE(is_problem(server.post("/runs/0123456789abcdef/cancel", ""), 404));
  EXPECT_TRUE(is_problem(server.del("/runs/0123456789abcdef"), 404));
  EXPECT_TRUE(is_problem(server.get("/nowhere"), 404));
  EXPECT_TRUE(is_problem(server.post("/nowhere", "{}"), 404));

  const Reply wrong = server.post("/healthz", "{}");
  EXPECT_TRUE(is_problem(wrong, 405));
  EXPECT_NE(wrong.header("Allow").find("GET"), std::string::npos);
  EXPECT_TRUE(is_problem(reply_of(server.client().Put("/runs", "{}", "application/json")), 405));
  EXPECT_TRUE(is_problem(server.del("/runs"), 405));
  // A POST without a body (no Content-Length) is answered at once, not after a read timeout.
  const auto start = std::chrono::steady_clock::now();
  httplib::Request bare;
  bare.method = "POST";
  bare.path = "/healthz";
  EXPECT_EQ(reply_of(server.client().send(bare)).status, 405);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 3s);
}

TEST(Server, ResultsOfAnUnfinishedRunAreAConflict) {
  TestServer server(0);  // no worker: runs stay queued
  const std::string id = server.create(kTinyRun);
  const std::string run = "/runs/" + id;
  for (const char* suffix : {"/texture", "/series", "/network", "/clusters", "/data.h5"}) {
    EXPECT_TRUE(is_problem(server.get(run + suffix), 409)) << suffix;
  }
  EXPECT_EQ(server.get("/runs/" + id).document()["status"], "queued");
  EXPECT_TRUE(is_problem(server.del("/runs/" + id), 409));
}

TEST(Server, CancelAQueuedRunThenDeleteIt) {
  TestServer server(0);
  const std::string id = server.create(kTinyRun);
  const Reply cancelled = server.post("/runs/" + id + "/cancel", "");
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  EXPECT_EQ(cancelled.document()["status"], "cancelled");
  EXPECT_TRUE(is_rfc3339_utc(cancelled.document()["finished_at"]));
  EXPECT_TRUE(is_problem(server.post("/runs/" + id + "/cancel", ""), 409));
  EXPECT_TRUE(is_problem(server.get("/runs/" + id + "/texture"), 409));
  EXPECT_EQ(server.del("/runs/" + id).status, 204);
  EXPECT_TRUE(is_problem(server.get("/runs/" + id), 404));
}

TEST(Server, CancelARunningRun) {
  TestServer server(1);
  const std::string id = server.create(kSlowRun);
  server.wait_for(id, [](const json& run) { return run.value("status", "") == "running"; });
  const Reply cancelled = server.post("/runs/" + id + "/cancel", "");
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  EXPECT_EQ(cancelled.document()["status"], "cancelled");
  // The worker lets go of it (the experiment polls the flag every step) and takes the next.
  const std::string next = server.create(kTinyRun);
  EXPECT_EQ(server.wait_finished(next)["status"], "succeeded");
  EXPECT_EQ(server.get("/runs/" + id).document()["status"], "cancelled");
  EXPECT_FALSE(std::filesystem::exists(server.dir() / "data" / "runs" / (id + ".h5")));
  EXPECT_TRUE(is_problem(server.post("/runs/" + next + "/cancel", ""), 409));
}

TEST(Server, ProgressIsReportedWhileRunning) {
  TestServer server(1);
  const std::string id = server.create(kSlowRun);
  const json run = server.wait_for(id, [](const json& r) {
    return r.value("status", "") == "running" && r["progress"]["phase"] == "tilt" &&
           r["progress"]["theta"].get<double>() > 0.0;
  });
  EXPECT_GT(run["progress"]["fraction"].get<double>(), 0.0);
  EXPECT_LT(run["progress"]["fraction"].get<double>(), 1.0);
  EXPECT_EQ(server.post("/runs/" + id + "/cancel", "").status, 200);
}

TEST(Server, QueueFullAnswers429WithRetryAfter) {
  TestServer server(0, 2);
  server.create(kTinyRun);
  server.create(kTinyRun);
  const Reply full = server.post("/runs", kTinyRun.dump());
  EXPECT_TRUE(is_problem(full, 429));
  EXPECT_FALSE(full.header("Retry-After").empty());
  EXPECT_EQ(server.get("/runs").document()["runs"].size(), 2u);
}

TEST(Server, ListIsNewestFirstPaginatedAndFiltered) {
  TestServer server(0);
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    json params = kTinyRun;
    params["name"] = "run " + std::to_string(i);
    ids.push_back(server.create(params));
  }
  EXPECT_EQ(server.post("/runs/" + ids[1] + "/cancel", "").status, 200);
  EXPECT_EQ(server.post("/runs/" + ids[3] + "/cancel", "").status, 200);

  std::vector<std::string> listed;
  std::string path = "/runs?limit=2";
  for (int page = 0; page < 10; ++page) {
    const json doc = server.get(path).document();
    ASSERT_TRUE(doc["runs"].is_array()) << doc.dump();
    EXPECT_LE(doc["runs"].size(), 2u);
    for (const json& run : doc["runs"]) listed.push_back(run["id"]);
    if (doc["next_page_token"].is_null()) break;
    path = "/runs?limit=2&page_token=" + doc["next_page_token"].get<std::string>();
  }
  EXPECT_EQ(listed, (std::vector<std::string>{ids[4], ids[3], ids[2], ids[1], ids[0]}));
  EXPECT_EQ(server.get("/runs").document()["runs"][0]["name"], "run 4");

  const json cancelled = server.get("/runs?status=cancelled").document();
  ASSERT_EQ(cancelled["runs"].size(), 2u);
  EXPECT_EQ(cancelled["runs"][0]["id"], ids[3]);
  EXPECT_TRUE(cancelled["next_page_token"].is_null());
  EXPECT_EQ(server.get("/runs?status=queued,cancelled").document()["runs"].size(), 5u);
  const json queued = server.get("/runs?status=queued&limit=1").document();
  ASSERT_EQ(queued["runs"].size(), 1u);
  EXPECT_EQ(queued["runs"][0]["id"], ids[4]);
  const json next = server
                        .get("/runs?status=queued&limit=1&page_token=" +
                             queued["next_page_token"].get<std::string>())
                        .document();
  EXPECT_EQ(next["runs"][0]["id"], ids[2]);

  for (const auto& [query, field] :
       std::vector<std::pair<std::string, std::string>>{{"status=done", "status"},
                                                        {"limit=0", "limit"},
                                                        {"limit=101", "limit"},
                                                        {"limit=abc", "limit"},
                                                        {"page_token=zz", "page_token"},
                                                        {"colour=red", "colour"}}) {
    const Reply bad = server.get("/runs?" + query);
    EXPECT_TRUE(is_problem(bad, 422)) << query;
    EXPECT_EQ(problem_fields(bad), std::set<std::string>{field}) << query;
  }
}

TEST(Server, TokenGuardsTheMutatingEndpoints) {
  TestServer server(0, 64, "s3cret-token");
  const httplib::Headers good = {{"Authorization", "Bearer s3cret-token"}};
  const httplib::Headers bad = {{"Authorization", "Bearer wrong"}};

  const Reply anonymous = server.post("/runs", kTinyRun.dump());
  EXPECT_TRUE(is_problem(anonymous, 401));
  EXPECT_FALSE(anonymous.header("WWW-Authenticate").empty());
  EXPECT_TRUE(is_problem(server.post("/runs", kTinyRun.dump(), "application/json", bad), 401));
  const std::string id = server.create(kTinyRun, good);
  ASSERT_FALSE(id.empty());

  // Reading needs no token.
  EXPECT_EQ(server.get("/runs/" + id).status, 200);
  EXPECT_EQ(server.get("/runs").status, 200);

  EXPECT_TRUE(is_problem(server.post("/runs/" + id + "/cancel", ""), 401));
  EXPECT_EQ(server.post("/runs/" + id + "/cancel", "", "application/json", good).status, 200);
  EXPECT_TRUE(is_problem(server.del("/runs/" + id), 401));
  EXPECT_TRUE(is_problem(server.del("/runs/" + id, bad), 401));
  EXPECT_EQ(server.del("/runs/" + id, good).status, 204);

  const std::string study = json{{"base", kTinyRun}, {"vary", {{"seed", {1, 2}}}}}.dump();
  EXPECT_TRUE(is_problem(server.post("/studies", study), 401));
  const Reply created = server.post("/studies", study, "application/json", good);
  ASSERT_EQ(created.status, 202) << created.body;
  const std::string study_id = created.document()["id"];
  EXPECT_EQ(server.get("/studies/" + study_id).status, 200);
  EXPECT_TRUE(is_problem(server.post("/studies/" + study_id + "/cancel", ""), 401));
  EXPECT_EQ(server.post("/studies/" + study_id + "/cancel", "", "application/json", good).status,
            200);
  EXPECT_TRUE(is_problem(server.del("/studies/" + study_id, bad), 401));
  EXPECT_EQ(server.del("/studies/" + study_id, good).status, 204);
}

TEST(Server, PrivateReadsNeedTheTokenToo) {
  TestServer server(0, 64, "s3cret-token", std::nullopt, /*private_reads=*/true);
  const httplib::Headers good = {{"Authorization", "Bearer s3cret-token"}};
  const std::string id = server.create(kTinyRun, good);
  ASSERT_FALSE(id.empty());
  for (const std::string& path : std::vector<std::string>{
           "/runs", "/runs/" + id, "/runs/" + id + "/texture", "/runs/" + id + "/series",
           "/runs/" + id + "/network", "/runs/" + id + "/data.h5", "/runs/nope", "/studies",
           "/studies/nope", "/studies/nope/summary", "/studies/nope/runs.csv"}) {
    const Reply anonymous = server.get(path);
    EXPECT_TRUE(is_problem(anonymous, 401)) << path;
    EXPECT_NE(anonymous.body.find("Bearer"), std::string::npos) << path;
  }
  EXPECT_EQ(server.get("/runs/" + id, good).status, 200);
  EXPECT_EQ(server.get("/runs", good).status, 200);
  // What a page and a probe need before they have the token stays open.
  EXPECT_EQ(server.get("/healthz").status, 200);
  EXPECT_EQ(server.get("/params").status, 200);
  EXPECT_EQ(server.get("/").status, 200);
}

// The value of the exposition's sample `series` (its name and labels, exactly as printed), or
// -1 when it is not there.
double metric(const std::string& exposition, const std::string& series) {
  std::istringstream lines(exposition);
  for (std::string line; std::getline(lines, line);) {
    if (line.size() > series.size() && line.compare(0, series.size(), series) == 0 &&
        line[series.size()] == ' ') {
      return std::stod(line.substr(series.size() + 1));
    }
  }
  return -1;
}

TEST(Server, MetricsCountRequestsRunsAndTheBytesOnDisk) {
  TestServer server;
  const std::string id = server.create(kTinyRun);
  ASSERT_EQ(server.wait_finished(id)["status"], "succeeded");
  EXPECT_EQ(server.get("/runs/0123456789abcdef").status, 404);

  const Reply scraped = server.get("/metrics");
  ASSERT_EQ(scraped.status, 200);
  EXPECT_EQ(scraped.header("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  const std::string& text = scraped.body;
  EXPECT_EQ(
      metric(text, R"(granular_http_requests_total{method="POST",route="/runs",status="202"})"), 1);
  EXPECT_EQ(metric(text, R"(granular_http_requests_total{method="GET",route="/runs/{id}",)"
                         R"(status="404"})"),
            1);
  EXPECT_GE(metric(text, R"(granular_http_request_duration_seconds_count{method="GET",)"
                         R"(route="/runs/{id}"})"),
            2);
  EXPECT_EQ(metric(text, R"(granular_runs{status="succeeded"})"), 1);
  EXPECT_EQ(metric(text, R"(granular_runs{status="queued"})"), 0);
  EXPECT_EQ(metric(text, "granular_queue_depth"), 0);
  EXPECT_EQ(metric(text, "granular_workers"), 1);
  EXPECT_EQ(metric(text, R"(granular_runs_finished_total{status="succeeded"})"), 1);
  EXPECT_EQ(metric(text, R"(granular_run_phase_seconds_count{phase="tilt"})"), 1);
  EXPECT_GT(metric(text, R"(granular_run_phase_seconds_sum{phase="total"})"), 0);

  // The run's HDF5 file and its XDMF description.
  double run_bytes = 0;
  for (const auto& entry : std::filesystem::directory_iterator(server.dir() / "data" / "runs")) {
    run_bytes += static_cast<double>(entry.file_size());
  }
  ASSERT_GT(run_bytes, 0);
  EXPECT_EQ(metric(text, R"(granular_disk_bytes{kind="run_files"})"), run_bytes);
  EXPECT_GT(metric(text, R"(granular_disk_bytes{kind="database"})"), 0);
  EXPECT_EQ(metric(text, "granular_reclaimed_bytes_total"), 0);

  ASSERT_EQ(server.del("/runs/" + id).status, 204);
  const std::string after = server.get("/metrics").body;
  EXPECT_EQ(metric(after, "granular_reclaimed_bytes_total"), run_bytes);
  EXPECT_EQ(metric(after, R"(granular_disk_bytes{kind="run_files"})"), 0);
  EXPECT_EQ(metric(after, R"(granular_runs{status="succeeded"})"), 0);
}

TEST(Server, MetricsNeedTheTokenWhenOneIsSet) {
  TestServer server(0, 64, "s3cret-token");
  EXPECT_TRUE(is_problem(server.get("/metrics"), 401));
  EXPECT_EQ(server.get("/metrics", {{"Authorization", "Bearer s3cret-token"}}).status, 200);
}

TEST(Server, LargeAnswersAreCompressedEachCodingWithItsOwnEtag) {
  TestServer server;
  const std::string id = server.create(kTinyRun);
  ASSERT_EQ(server.wait_finished(id)["status"], "succeeded");
  const Reply identity = server.get("/runs/" + id + "/series", {{"Accept-Encoding", "identity"}});
  ASSERT_EQ(identity.status, 200);
  EXPECT_EQ(identity.header("Content-Encoding"), "");
  EXPECT_EQ(identity.header("Vary"), "Accept-Encoding");
  ASSERT_GT(identity.body.size(), nscd::http::kMinCompressedBytes);

  // The raw bytes of each coding, and the same document once httplib's client decodes them.
  httplib::Client raw("127.0.0.1", server.port());
  raw.set_decompress(false);
  for (const auto& [accept, coding] :
       std::vector<std::pair<std::string, std::string>>{{"gzip", "gzip"}, {"gzip, br", "br"}}) {
    const Reply coded =
        reply_of(raw.Get(("/runs/" + id + "/series").c_str(), {{"Accept-Encoding", accept}}));
    ASSERT_EQ(coded.status, 200);
    EXPECT_EQ(coded.header("Content-Encoding"), coding);
    EXPECT_EQ(coded.header("Vary"), "Accept-Encoding");
    EXPECT_LT(coded.body.size(), identity.body.size() / 2) << coding;
    const Reply decoded = server.get("/runs/" + id + "/series", {{"Accept-Encoding", accept}});
    EXPECT_EQ(decoded.body, identity.body) << coding;
  }
  // CSV too, and not a second time by httplib.
  const Reply csv = reply_of(
      raw.Get(("/runs/" + id + "/series?format=csv").c_str(), {{"Accept-Encoding", "gzip, br"}}));
  EXPECT_EQ(csv.header("Content-Encoding"), "br");
  EXPECT_EQ(
      server.get("/runs/" + id + "/series?format=csv", {{"Accept-Encoding", "br"}}).body,
      server.get("/runs/" + id + "/series?format=csv", {{"Accept-Encoding", "identity"}}).body);

  // The texture's ETag, per coding; a condition on the coded one is a 304 naming it.
  const std::string path = "/runs/" + id + "/texture";
  const std::string plain_tag = server.get(path, {{"Accept-Encoding", "identity"}}).header("ETag");
  const Reply gzipped = reply_of(raw.Get(path.c_str(), {{"Accept-Encoding", "gzip"}}));
  ASSERT_EQ(gzipped.header("Content-Encoding"), "gzip");
  const std::string gzip_tag = gzipped.header("ETag");
  EXPECT_EQ(gzip_tag, plain_tag.substr(0, plain_tag.size() - 1) + "-gzip\"");
  const Reply unchanged =
      reply_of(raw.Get(path.c_str(), {{"Accept-Encoding", "gzip"}, {"If-None-Match", gzip_tag}}));
  EXPECT_EQ(unchanged.status, 304);
  EXPECT_EQ(unchanged.header("ETag"), gzip_tag);
  EXPECT_EQ(reply_of(raw.Get(path.c_str(),
                             {{"Accept-Encoding", "identity"}, {"If-None-Match", plain_tag}}))
                .status,
            304);
  EXPECT_EQ(reply_of(raw.Get(path.c_str(),
                             {{"Accept-Encoding", "gzip"}, {"If-None-Match", "\"other-gzip\""}}))
                .status,
            200);

  // Small answers go as they are.
  const Reply small = reply_of(raw.Get("/healthz", {{"Accept-Encoding", "gzip"}}));
  EXPECT_EQ(small.header("Content-Encoding"), "");
  EXPECT_EQ(json::parse(small.body)["status"], "ok");
}

TEST(Server, ServesTheStaticPageWithoutEscapingItsFolder) {
  TestServer server(0);
  const Reply page = server.get("/");
  ASSERT_EQ(page.status, 200);
  EXPECT_NE(page.body.find("granular"), std::string::npos);
  EXPECT_EQ(server.get("/?run=0123456789abcdef").body, page.body);
  EXPECT_EQ(server.get("/index.html").body, page.body);
  for (const std::string path : {"/../secret.txt", "/%2e%2e/secret.txt", "/..%2fsecret.txt"}) {
    const Reply escaped = server.get(path);
    EXPECT_NE(escaped.status, 200) << path;
    EXPECT_EQ(escaped.body.find("do not serve"), std::string::npos) << path;
  }
}

TEST(Server, ShutdownPutsARunningRunBackInTheQueueAndARestartFinishesIt) {
  const std::filesystem::path dir = fresh_directory();
  std::string id;
  {
    TestServer server(1, 64, {}, dir);
    id = server.create(kSlowRun);
    server.wait_for(id, [](const json& run) { return run.value("status", "") == "running"; });
    EXPECT_TRUE(server.app().stop(10s));  // the experiment stops at its next step
  }
  {
    auto store = nscd::storage::RunStore::open(dir / "data" / "runs.sqlite3");
    ASSERT_TRUE(store.ok());
    auto run = store.value()->get(id);
    ASSERT_TRUE(run.ok() && run.value());
    EXPECT_EQ(run.value()->status, nscd::storage::RunStatus::queued);
  }
  {
    TestServer server(1, 64, {}, dir);
    server.wait_for(id, [](const json& run) {
      return run.value("status", "") == "running" && run.value("attempts", 0) == 2;
    });
    EXPECT_EQ(server.post("/runs/" + id + "/cancel", "").status, 200);
  }
  std::error_code error;
  std::filesystem::remove_all(dir, error);
}

TEST(Server, RunsLeftRunningByACrashAreRestarted) {
  const std::filesystem::path dir = fresh_directory();
  std::filesystem::create_directories(dir / "data");
  std::string id = "00000000000000aa";
  {
    // What a kill -9 leaves: a run marked running that no process runs.
    auto store = nscd::storage::RunStore::open(dir / "data" / "runs.sqlite3");
    ASSERT_TRUE(store.ok());
    ASSERT_EQ(store.value()->create(id, "crashed", kTinyRun.dump(), 64),
              nscd::storage::RunStore::CreateOutcome::created);
    auto claimed = store.value()->claim_next();
    ASSERT_TRUE(claimed.ok() && claimed.value());
  }
  {
    TestServer server(1, 64, {}, dir);
    const json run = server.wait_finished(id);
    EXPECT_EQ(run["status"], "succeeded") << run.dump();
    EXPECT_EQ(run["attempts"], 2);
    EXPECT_EQ(run["name"], "crashed");
  }
  std::error_code error;
  std::filesystem::remove_all(dir, error);
}

// A kill between DELETE's removal of the row and of the file leaves a file of no run: it goes
// at the next start, and the files of runs that exist stay.
TEST(Server, RunFilesOfDeletedRunsAreRemovedAtStart) {
  const std::filesystem::path dir = fresh_directory();
  std::string kept;
  {
    TestServer server(1, 64, {}, dir);
    kept = server.create(kTinyRun);
    EXPECT_EQ(server.wait_finished(kept)["status"], "succeeded");
  }
  const std::filesystem::path runs = dir / "data" / "runs";
  std::ofstream(runs / "00000000000000bb.h5") << "left by a killed DELETE";
  std::ofstream(runs / "notes.txt") << "not a run file";
  {
    TestServer server(0, 64, {}, dir);
    EXPECT_FALSE(std::filesystem::exists(runs / "00000000000000bb.h5"));
    EXPECT_TRUE(std::filesystem::exists(runs / (kept + ".h5")));
    EXPECT_TRUE(std::filesystem::exists(runs / "notes.txt"));
    EXPECT_EQ(server.get("/runs/" + kept + "/texture").status, 200);
  }
  std::error_code error;
  std::filesystem::remove_all(dir, error);
}

TEST(Server, PostsThatWouldPassTheDiskLimitAre507) {
  const std::filesystem::path dir = fresh_directory();
  {
    TestServer server(1, 64, {}, dir);
    ASSERT_EQ(server.wait_finished(server.create(kTinyRun))["status"], "succeeded");
  }
  const nscd::app::DiskUse use = nscd::app::measure_disk_use(dir / "data");
  ASSERT_EQ(use.run_file_count, 1);
  const std::uintmax_t run = use.run_files;
  const auto limited = [](std::uintmax_t bytes) {
    return [bytes](nscd::app::ServerConfig& config) { config.max_disk_bytes = bytes; };
  };
  {
    // Room for half a run: nothing that adds to the folder is taken.
    TestServer server(0, 64, {}, dir, false, limited(use.total() + run / 2));
    const Reply refused = server.post("/runs", kTinyRun.dump());
    ASSERT_TRUE(is_problem(refused, 507)) << refused.body;
    const json problem = refused.document();
    EXPECT_EQ(problem["limit_bytes"], use.total() + run / 2);
    EXPECT_GE(problem["used_bytes"].get<std::uintmax_t>(), use.total() - use.database);
    EXPECT_GT(problem["projected_bytes"].get<std::uintmax_t>(), use.total() + run / 2);
    EXPECT_NE(problem["detail"].get<std::string>().find("--max-disk"), std::string::npos);
    const std::string study = json{{"base", kTinyRun}, {"vary", {{"seed", {1, 2}}}}}.dump();
    EXPECT_TRUE(is_problem(server.post("/studies", study), 507));
    EXPECT_EQ(server.get("/runs").document()["runs"].size(), 1u);
    EXPECT_EQ(server.get("/studies").document()["studies"].size(), 0u);
  }
  {
    // Room for a run and a half: one more is queued, a study of two is not.
    TestServer server(0, 64, {}, dir, false, limited(use.total() + run * 3 / 2));
    EXPECT_EQ(server.post("/runs", kTinyRun.dump()).status, 202);
    const std::string study = json{{"base", kTinyRun}, {"vary", {{"seed", {1, 2}}}}}.dump();
    EXPECT_TRUE(is_problem(server.post("/studies", study), 507));
    // The queued run counts as a run file to come.
    EXPECT_TRUE(is_problem(server.post("/runs", kTinyRun.dump()), 507));
  }
  std::error_code error;
  std::filesystem::remove_all(dir, error);
}

// The reads are answered while the worker runs an experiment: the run is seen running before
// the readers start and after they end (a tiny run used to finish before they overlapped).
TEST(Server, HandlersRunConcurrentlyWithAWorker) {
  TestServer server(1);
  const std::string id = server.create(kSlowRun);
  server.wait_for(id, [](const json& run) { return run.value("status", "") == "running"; });
  std::vector<std::thread> readers;
  readers.reserve(4);
  std::atomic<int> failures{0};
  for (int t = 0; t < 4; ++t) {
    readers.emplace_back([&] {
      httplib::Client client("127.0.0.1", server.port());
      for (int i = 0; i < 25; ++i) {
        const auto result = client.Get(("/runs/" + id).c_str());
        if (!result || result->status != 200) ++failures;
      }
    });
  }
  for (std::thread& reader : readers) reader.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(server.get("/runs/" + id).document()["status"], "running");
  EXPECT_EQ(server.post("/runs/" + id + "/cancel", "").status, 200);
}

// --- Uploaded beds (POST /beds) ---------------------------------------------------------

using nscd::test_support::little_bed;  // the 4 D wide bed by hand (tests/support)

TEST(Server, BedUploadIsIdempotentAndServedBack) {
  TestServer server(0);
  const Reply created = server.post("/beds", little_bed().dump());
  ASSERT_EQ(created.status, 201) << created.body;
  const json bed = created.document();
  const std::string id = bed.value("id", "");
  EXPECT_TRUE(is_hex_id(id)) << id;
  EXPECT_EQ(created.header("Location"), "/beds/" + id);
  EXPECT_EQ(bed["width"], 4.0);
  EXPECT_EQ(bed["free_grains"], 4);
  EXPECT_EQ(bed["base_grains"], 4);
  EXPECT_GT(bed["height"].get<double>(), 1.0);
  EXPECT_TRUE(bed.contains("solid_fraction"));
  EXPECT_TRUE(std::filesystem::exists(server.dir() / "data" / "beds" / "uploaded" / (id + ".h5")));
  // Its fabric at rest, by hand: each free grain sits in the cradle of two base grains, held
  // by them alone (normals at 60 and 120 degrees, the same force): 2 contacts per free grain,
  // Phi = diag(cos^2 60, sin^2 60) = diag(0.25, 0.75), a = 2 (0.75 - 0.25) = 1, vertical.
  // (How a cradle's weight is shared between its two contacts is the solver's choice: a grain
  // on two frictional contacts is statically indeterminate. The strong ones are some of them.)
  const json& fabric = bed["fabric"];
  EXPECT_EQ(fabric["friction"], 0.5);
  EXPECT_EQ(fabric["contacts"], 8);
  EXPECT_NEAR(fabric["coordination"].get<double>(), 2.0, 1e-12);
  EXPECT_EQ(fabric["rattler_fraction"], 0.0);
  EXPECT_NEAR(fabric["fabric_all"]["anisotropy"].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(fabric["fabric_all"]["direction"].get<double>(), 90.0, 1e-6);
  EXPECT_LT(fabric["fabric_strong"]["contacts"].get<int>(), 8);
  EXPECT_EQ(fabric["layer_thickness"], 1.0);
  ASSERT_EQ(fabric["solid_fraction_profile"].size(), 1u);  // the bed is 1.37 D high
  EXPECT_TRUE(fabric["converged"].get<bool>());

  // The same grains spelled otherwise: the same bed, 200.
  json again = json::parse(little_bed().dump(2));
  again["grain_fixed"] = {true, true, true, true, false, false, false, false};
  const Reply repeated = server.post("/beds", again.dump(2));
  ASSERT_EQ(repeated.status, 200) << repeated.body;
  EXPECT_EQ(repeated.document(), bed);
  EXPECT_EQ(repeated.header("Location"), "/beds/" + id);

  const Reply got = server.get("/beds/" + id);
  ASSERT_EQ(got.status, 200) << got.body;
  EXPECT_EQ(got.document(), bed);
  const Reply data = server.get("/beds/" + id + "/data.json");
  ASSERT_EQ(data.status, 200) << data.body;
  EXPECT_EQ(data.document(), little_bed());
  // The document served is the canonical one: uploading it gives the same id.
  EXPECT_EQ(server.post("/beds", data.body).document().value("id", ""), id);

  for (const std::string unknown : {"0123456789abcdef", "ZZ", "..%2f..%2fruns.sqlite3"}) {
    EXPECT_TRUE(is_problem(server.get("/beds/" + unknown), 404)) << unknown;
    EXPECT_TRUE(is_problem(server.get("/beds/" + unknown + "/data.json"), 404)) << unknown;
  }
  EXPECT_TRUE(is_problem(server.del("/beds/" + id), 405));
}

TEST(Server, BadBedsAreRefusedWithWhatIsWrong) {
  TestServer server(0);
  EXPECT_TRUE(is_problem(server.post("/beds", "{\"width\": "), 400));
  EXPECT_TRUE(is_problem(server.post("/beds", "<bed/>", "application/xml"), 415));

  json overlap = little_bed();
  overlap["grain_position"][6] = {1.2, std::sqrt(0.75)};
  const Reply overlapping = server.post("/beds", overlap.dump());
  EXPECT_TRUE(is_problem(overlapping, 422)) << overlapping.body;
  EXPECT_EQ(problem_fields(overlapping), std::set<std::string>{"grains"});
  EXPECT_NE(overlapping.body.find("grains 4 and 6 overlap"), std::string::npos) << overlapping.body;

  json mismatched = little_bed();
  mismatched["grain_radius"].erase(0);
  mismatched["colour"] = "red";
  const Reply lengths = server.post("/beds", mismatched.dump());
  EXPECT_TRUE(is_problem(lengths, 422));
  EXPECT_EQ(problem_fields(lengths), (std::set<std::string>{"grain_radius", "colour"}));
  EXPECT_NE(lengths.body.find("has 7 entries, grain_position has 8"), std::string::npos)
      << lengths.body;

  json outside = little_bed();
  outside["grain_position"][5] = {4.0, std::sqrt(0.75)};
  const Reply out = server.post("/beds", outside.dump());
  EXPECT_TRUE(is_problem(out, 422));
  EXPECT_NE(out.body.find("grain 5"), std::string::npos) << out.body;

  // Nothing was stored by any of these.
  EXPECT_TRUE(std::filesystem::is_empty(server.dir() / "data" / "beds" / "uploaded"));

  // A run on a bed that was never uploaded, or on no bed id at all.
  const Reply unknown = server.post("/runs", R"({"bed": "0123456789abcdef"})");
  EXPECT_TRUE(is_problem(unknown, 422)) << unknown.body;
  EXPECT_EQ(problem_fields(unknown), std::set<std::string>{"bed"});
  EXPECT_NE(unknown.body.find("no uploaded bed with id 0123456789abcdef"), std::string::npos);
  const Reply malformed = server.post("/runs", R"({"bed": "../../etc/passwd"})");
  EXPECT_TRUE(is_problem(malformed, 422));
  EXPECT_EQ(problem_fields(malformed), std::set<std::string>{"bed"});
  EXPECT_EQ(server.get("/runs").document()["runs"].size(), 0u);
}

TEST(Server, BedUploadsHaveTheirOwnBodyLimitAndNeedTheToken) {
  TestServer server(0, 64, "s3cret-token");
  const httplib::Headers good = {{"Authorization", "Bearer s3cret-token"}};
  EXPECT_TRUE(is_problem(server.post("/beds", little_bed().dump()), 401));

  // 20 000 free grains in rows on 400 base grains, 400 D wide: about 1 MB, within the limit.
  json big = {{"width", 400.0}};
  big["grain_position"] = json::array();
  big["grain_radius"] = json::array();
  big["grain_fixed"] = json::array();
  for (int row = 0; row <= 50; ++row) {
    for (int column = 0; column < 400; ++column) {
      big["grain_position"].push_back({column + 0.5, 1.0 * row});
      big["grain_radius"].push_back(0.49);
      big["grain_fixed"].push_back(row == 0 ? 1 : 0);
    }
  }
  const std::string body = big.dump();
  ASSERT_GT(body.size(), 64u * 1024);
  const Reply accepted = server.post("/beds", body, "application/json", good);
  ASSERT_EQ(accepted.status, 201) << accepted.body.substr(0, 300);
  EXPECT_EQ(accepted.document()["free_grains"], 20000);

  // Beyond 8 MiB: refused by its Content-Length before it is read. /runs keeps 64 KiB.
  const std::string oversized =
      raw_exchange(server.port(),
                   "POST /beds HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
                   "Authorization: Bearer s3cret-token\r\nContent-Length: 9000000\r\n\r\n");
  EXPECT_EQ(oversized.substr(0, 12), "HTTP/1.1 413") << oversized;
  EXPECT_NE(oversized.find("8388608 bytes"), std::string::npos) << oversized;
  const std::string runs =
      raw_exchange(server.port(),
                   "POST /runs HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
                   "Authorization: Bearer s3cret-token\r\nContent-Length: 100000\r\n\r\n");
  EXPECT_EQ(runs.substr(0, 12), "HTTP/1.1 413") << runs;
  EXPECT_NE(runs.find("65536 bytes"), std::string::npos) << runs;
}

TEST(Server, ARunOnAnUploadedBedTiltsThatBed) {
  TestServer server;
  // A small rained bed, exported as `granular bed` does.
  const std::string document = nscd::testing::rained_bed_document(60, 8.0, 5);
  ASSERT_FALSE(document.empty());
  const json grains = json::parse(document);
  const Reply uploaded = server.post("/beds", document);
  ASSERT_EQ(uploaded.status, 201) << uploaded.body;
  const std::string bed = uploaded.document()["id"];
  EXPECT_EQ(uploaded.document()["free_grains"], 60);

  // grains and width are those of the bed, not of the parameters.
  json params = kTinyRun;
  params["bed"] = bed;
  params["grains"] = 500;
  params["width"] = 40;
  const std::string id = server.create(params);
  const json run = server.wait_finished(id);
  ASSERT_EQ(run["status"], "succeeded") << run.dump();
  EXPECT_EQ(run["params"]["bed"], bed);
  EXPECT_EQ(run["result"]["bed"]["free_grains"], 60);
  EXPECT_EQ(run["result"]["bed"]["base_grains"], uploaded.document()["base_grains"]);
  // The bed's fabric before the tilt, at the run's friction (the upload's is at 0.5).
  const json& fabric = run["result"]["bed"]["fabric"];
  EXPECT_EQ(fabric["friction"], 0.5);
  EXPECT_GT(fabric["contacts"].get<int>(), 60);
  EXPECT_GT(fabric["coordination"].get<double>(), 2.0);
  EXPECT_FALSE(fabric["fabric_all"]["anisotropy"].is_null());
  EXPECT_FALSE(run["result"]["bed_from_cache"].get<bool>());
  const json network = server.get("/runs/" + id + "/network").document();
  EXPECT_EQ(network["grains"]["x"].size(), grains["grain_radius"].size());
  // No rain was cached for it.
  for (const auto& entry : std::filesystem::directory_iterator(server.dir() / "data" / "beds")) {
    EXPECT_TRUE(entry.is_directory()) << entry.path();
  }
}

// A rain exported with its velocities (as `granular bed` does) and tilted from the upload gives
// the run that rained it, bit for bit: the same texture document and series.
TEST(Server, AnExportedRainTiltsToTheBitsOfTheRunThatRainedIt) {
  TestServer server;
  const json params = {{"grains", 60},      {"width", 8},        {"seed", 5},
                       {"tilt_rate", 0.05}, {"time_step", 0.02}, {"snapshot_every", 0.1},
                       {"theta_max", 40}};
  const json document = json::parse(nscd::testing::bed_document_of_run(params.dump()));
  ASSERT_TRUE(document.contains("grain_velocity"));
  ASSERT_TRUE(document.contains("grain_angular_velocity"));
  const Reply uploaded = server.post("/beds", document.dump());
  ASSERT_EQ(uploaded.status, 201) << uploaded.body;
  // The velocities are the bed's: served back as they were sent.
  EXPECT_EQ(server.get("/beds/" + uploaded.document()["id"].get<std::string>() + "/data.json")
                .document()["grain_velocity"],
            document["grain_velocity"]);

  const std::string from_rain = server.create(params);
  json on_bed = params;
  on_bed["bed"] = uploaded.document()["id"];
  const std::string from_upload = server.create(on_bed);
  ASSERT_EQ(server.wait_finished(from_rain)["status"], "succeeded");
  ASSERT_EQ(server.wait_finished(from_upload)["status"], "succeeded");
  for (const char* route : {"/texture", "/series"}) {
    const Reply a = server.get(std::string("/runs/").append(from_rain).append(route));
    const Reply b = server.get(std::string("/runs/").append(from_upload).append(route));
    ASSERT_EQ(a.status, 200);
    EXPECT_EQ(a.body, b.body) << route;
  }

  // At rest, the same grains give another series: the velocities are what carries the bits.
  json at_rest = document;
  at_rest.erase("grain_velocity");
  at_rest.erase("grain_angular_velocity");
  const Reply resting = server.post("/beds", at_rest.dump());
  ASSERT_EQ(resting.status, 201) << resting.body;
  EXPECT_NE(resting.document()["id"], uploaded.document()["id"]);
  json on_rest = params;
  on_rest["bed"] = resting.document()["id"];
  const std::string from_rest = server.create(on_rest);
  ASSERT_EQ(server.wait_finished(from_rest)["status"], "succeeded");
  EXPECT_NE(server.get("/runs/" + from_rest + "/series").body,
            server.get("/runs/" + from_rain + "/series").body);
}

// Every registered route is documented in api/openapi.yaml, with its method.
// Polls GET /studies/{id} until it is finished, at most a minute.
json wait_study_finished(TestServer& server, const std::string& id) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  json study;
  while (std::chrono::steady_clock::now() < deadline) {
    study = server.get("/studies/" + id).document();
    const std::string status = study.value("status", "");
    if (status == "succeeded" || status == "failed" || status == "cancelled") return study;
    std::this_thread::sleep_for(20ms);
  }
  ADD_FAILURE() << "timed out waiting on study " << id << ": " << study.dump();
  return study;
}

TEST(Server, AStudyRunsEveryPointAndSummarisesItsSeeds) {
  TestServer server(2);
  // Every run must avalanche for theta_c's statistics: seed 2's deposit at mu = 0.6 creeps
  // from 30 degrees and flows only past 40, the tiny run's theta_max.
  json base = kTinyRun;
  base["theta_max"] = 60;
  const json body = {
      {"name", "mu"}, {"base", base}, {"vary", {{"friction", {0.3, 0.6}}, {"seed", {1, 2}}}}};
  const Reply created = server.post("/studies", body.dump());
  ASSERT_EQ(created.status, 202) << created.body;
  const json study = created.document();
  const std::string id = study.value("id", "");
  ASSERT_TRUE(is_hex_id(id));
  EXPECT_EQ(created.header("Location"), "/studies/" + id);
  EXPECT_EQ(study["runs_total"], 4);
  EXPECT_EQ(study["axes"], json::parse(R"(["friction", "seed"])"));
  EXPECT_EQ(study["links"]["page"], "/?study=" + id);
  ASSERT_EQ(study["runs"].size(), 4u);
  EXPECT_EQ(study["runs"][1]["point"], json::parse(R"({"friction": 0.3, "seed": 2})"));

  const json done = wait_study_finished(server, id);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["counts"]["succeeded"], 4);
  EXPECT_DOUBLE_EQ(done["progress"].get<double>(), 1.0);

  // The study's runs are ordinary runs, named after their point.
  std::vector<json> textures;
  for (const json& run : done["runs"]) {
    const json resource = server.get("/runs/" + run["id"].get<std::string>()).document();
    EXPECT_EQ(resource["params"]["friction"], run["point"]["friction"]);
    EXPECT_EQ(resource["params"]["grains"], 60);
    textures.push_back(server.get("/runs/" + run["id"].get<std::string>() + "/texture").document());
  }
  EXPECT_EQ(server.get("/runs/" + done["runs"][3]["id"].get<std::string>()).document()["name"],
            "mu friction=0.6 seed=2");

  const Reply summary_reply = server.get("/studies/" + id + "/summary");
  ASSERT_EQ(summary_reply.status, 200) << summary_reply.body;
  const json summary = summary_reply.document();
  EXPECT_EQ(summary["axes"], json::array({"friction"}));
  ASSERT_EQ(summary["points"].size(), 2u);
  for (std::size_t p = 0; p < 2; ++p) {
    // Two seeds: the mean, sd |a - b| / sqrt(2), and t(1) sd / sqrt(2) about the mean.
    const json& point = summary["points"][p];
    const double a = textures[2 * p]["theta_c"].get<double>();
    const double b = textures[2 * p + 1]["theta_c"].get<double>();
    const json& theta = point["stats"]["theta_c"];
    EXPECT_EQ(point["point"]["friction"], p == 0 ? 0.3 : 0.6);
    EXPECT_EQ(theta["n"], 2);
    EXPECT_NEAR(theta["mean"].get<double>(), 0.5 * (a + b), 1e-12);
    EXPECT_NEAR(theta["sd"].get<double>(), std::abs(a - b) / std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(theta["ci95"][1].get<double>() - theta["mean"].get<double>(),
                12.7062 * std::abs(a - b) / 2.0, 1e-9);
    const double p0 = 0.5 * (textures[2 * p]["p_xi"][0].get<double>() +
                             textures[2 * p + 1]["p_xi"][0].get<double>());
    EXPECT_NEAR(point["stats"]["p_xi_0"]["mean"].get<double>(), p0, 1e-12);
    EXPECT_NEAR(point["p_xi_mean"][0].get<double>(), p0, 1e-12);
    EXPECT_EQ(point["p_xi_mean"].size(), 101u);
  }
  // Computed when the last run finished and stored: two reads give the same document.
  EXPECT_EQ(server.get("/studies/" + id + "/summary").body, summary_reply.body);

  const Reply table = server.get("/studies/" + id + "/runs.csv");
  ASSERT_EQ(table.status, 200);
  EXPECT_EQ(table.header("Content-Type").rfind("text/csv", 0), 0u);
  EXPECT_EQ(std::count(table.body.begin(), table.body.end(), '\n'), 5);
  EXPECT_EQ(table.body.rfind("id,status,friction,seed,theta_c,", 0), 0u) << table.body;

  const json listed = server.get("/studies").document();
  ASSERT_EQ(listed["studies"].size(), 1u);
  EXPECT_EQ(listed["studies"][0]["id"], id);

  // A run of a study goes with its study only.
  const std::string first_run = done["runs"][0]["id"];
  EXPECT_TRUE(is_problem(server.del("/runs/" + first_run), 409));
  EXPECT_EQ(server.del("/studies/" + id).status, 204);
  EXPECT_TRUE(is_problem(server.get("/studies/" + id), 404));
  EXPECT_TRUE(is_problem(server.get("/runs/" + first_run), 404));
  EXPECT_FALSE(std::filesystem::exists(server.dir() / "data" / "runs" / (first_run + ".h5")));
}

// A study is taken whole while the queue has room, even past the limit; a full queue refuses
// the next study and run.
TEST(Server, AStudyLargerThanTheQueueIsQueuedWhole) {
  TestServer server(0, 3);
  const Reply created = server.post(
      "/studies", json{{"base", kTinyRun}, {"vary", {{"seed", {1, 2, 3, 4, 5}}}}}.dump());
  ASSERT_EQ(created.status, 202) << created.body;
  const json runs = server.get("/runs?status=queued").document()["runs"];
  ASSERT_EQ(runs.size(), 5u);
  // Newest first: the study's runs were queued in its order.
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(runs[i]["id"], created.document()["runs"][4 - i]["id"]) << i;
  }
  const Reply full =
      server.post("/studies", json{{"base", kTinyRun}, {"vary", {{"seed", {6}}}}}.dump());
  EXPECT_TRUE(is_problem(full, 429)) << full.body;
  EXPECT_FALSE(full.header("Retry-After").empty());
  EXPECT_TRUE(is_problem(server.post("/runs", kTinyRun.dump()), 429));
}

TEST(Server, ARunKnowsItsStudyAndTheListFiltersByStudy) {
  TestServer server(0, 64);
  const std::string alone = server.create(kTinyRun);
  const Reply created =
      server.post("/studies", json{{"base", kTinyRun}, {"vary", {{"seed", {1, 2}}}}}.dump());
  ASSERT_EQ(created.status, 202) << created.body;
  const std::string study = created.document()["id"];
  const std::string member = created.document()["runs"][0]["id"];
  EXPECT_TRUE(server.get("/runs/" + alone).document()["study"].is_null());
  const json run = server.get("/runs/" + member).document();
  EXPECT_EQ(run["study"], study);
  EXPECT_EQ(run["links"]["study"], "/studies/" + study);

  const json listed = server.get("/runs?study=" + study).document();
  ASSERT_EQ(listed["runs"].size(), 2u);
  for (const json& item : listed["runs"]) EXPECT_EQ(item["study"], study);
  EXPECT_EQ(server.get("/runs?study=" + study + "&status=running").document()["runs"].size(), 0u);
  EXPECT_EQ(server.get("/runs?study=" + study + "&status=queued&limit=1").document()["runs"].size(),
            1u);
  EXPECT_EQ(server.get("/runs").document()["runs"].size(), 3u);
  EXPECT_TRUE(is_problem(server.get("/runs?study=0123456789abcdef"), 404));
}

TEST(Server, StudiesAreValidatedCappedCancelledAndDeleted) {
  TestServer server(1, 3);
  const Reply bad = server.post(
      "/studies",
      json{{"base", {{"grains", 5}}}, {"vary", {{"friction", {0.3, 9}}, {"colour", {1}}}}}.dump());
  EXPECT_TRUE(is_problem(bad, 422)) << bad.body;
  EXPECT_EQ(problem_fields(bad), (std::set<std::string>{"base.grains", "vary.colour"}));
  const Reply range =
      server.post("/studies", json{{"base", kTinyRun}, {"vary", {{"friction", {0.3, 9}}}}}.dump());
  EXPECT_EQ(problem_fields(range), (std::set<std::string>{"vary.friction[1]"}));
  json seeds = json::array();
  for (int i = 0; i < 201; ++i) seeds.push_back(i);
  EXPECT_EQ(problem_fields(server.post("/studies", json{{"vary", {{"seed", seeds}}}}.dump())),
            (std::set<std::string>{"vary.seed"}));
  EXPECT_EQ(server.post("/studies", "{\"vary\": ").status, 400);
  const Reply created =
      server.post("/studies", json{{"base", kSlowRun}, {"vary", {{"seed", {1, 2, 3}}}}}.dump());
  ASSERT_EQ(created.status, 202) << created.body;
  const std::string id = created.document()["id"];
  const std::string first_run = created.document()["runs"][0]["id"];
  server.wait_for(first_run, [](const json& run) { return run.value("status", "") == "running"; });
  EXPECT_EQ(server.get("/studies/" + id).document()["status"], "running");
  EXPECT_TRUE(is_problem(server.del("/studies/" + id), 409));

  const Reply cancelled = server.post("/studies/" + id + "/cancel", "");
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  EXPECT_EQ(cancelled.document()["status"], "cancelled");
  EXPECT_EQ(cancelled.document()["counts"]["cancelled"], 3);
  EXPECT_TRUE(is_problem(server.post("/studies/" + id + "/cancel", ""), 409));
  const json summary = server.get("/studies/" + id + "/summary").document();
  EXPECT_EQ(summary["points"][0]["succeeded"], 0);
  EXPECT_TRUE(summary["points"][0]["stats"]["theta_c"]["mean"].is_null());
  EXPECT_EQ(server.del("/studies/" + id).status, 204);
  EXPECT_TRUE(is_problem(server.get("/studies/nope"), 404));
  EXPECT_TRUE(is_problem(server.post("/studies/nope/cancel", ""), 404));
  EXPECT_TRUE(is_problem(server.del("/studies/nope"), 404));
}

TEST(Server, AnIdempotencyKeyMakesARetryAnswerWithTheFirstRun) {
  const std::filesystem::path dir = fresh_directory();
  const httplib::Headers key = {{"Idempotency-Key", "run-7f3a"}};
  std::string id;
  {
    TestServer server(0, 64, {}, dir);
    const Reply first = server.post("/runs", kTinyRun.dump(), "application/json", key);
    ASSERT_EQ(first.status, 202) << first.body;
    id = first.document()["id"];
    EXPECT_TRUE(first.header(std::string(nscd::app::kReplayedHeader)).empty());
    // The same body spelt otherwise is the same body.
    const Reply retry = server.post("/runs", kTinyRun.dump(2), "application/json", key);
    ASSERT_EQ(retry.status, 202) << retry.body;
    EXPECT_EQ(retry.document()["id"], id);
    EXPECT_EQ(retry.header("Location"), "/runs/" + id);
    EXPECT_EQ(retry.header(std::string(nscd::app::kReplayedHeader)), "true");
    EXPECT_EQ(server.get("/runs").document()["runs"].size(), 1u);

    json other = kTinyRun;
    other["friction"] = 0.3;
    const Reply reused = server.post("/runs", other.dump(), "application/json", key);
    EXPECT_TRUE(is_problem(reused, 422)) << reused.body;
    EXPECT_EQ(problem_fields(reused), (std::set<std::string>{"Idempotency-Key"}));
    for (const std::string& bad : {std::string(300, 'k'), std::string("two words")}) {
      const Reply refused =
          server.post("/runs", kTinyRun.dump(), "application/json", {{"Idempotency-Key", bad}});
      EXPECT_TRUE(is_problem(refused, 400)) << bad;
      EXPECT_EQ(problem_fields(refused), (std::set<std::string>{"Idempotency-Key"}));
    }
    // Another route has keys of its own: the same key makes a study.
    const json study = {{"base", kTinyRun}, {"vary", {{"seed", {1, 2}}}}};
    const Reply made = server.post("/studies", study.dump(), "application/json", key);
    ASSERT_EQ(made.status, 202) << made.body;
    const Reply again = server.post("/studies", study.dump(), "application/json", key);
    EXPECT_EQ(again.document()["id"], made.document()["id"]);
    EXPECT_EQ(server.get("/runs").document()["runs"].size(), 3u);
    // Beds are named by their content; their keys are still checked.
    const std::string bed = nscd::testing::rained_bed_document(30, 6.0, 5);
    const httplib::Headers bed_key = {{"Idempotency-Key", "bed-1"}};
    EXPECT_EQ(server.post("/beds", bed, "application/json", bed_key).status, 201);
    EXPECT_EQ(server.post("/beds", bed, "application/json", bed_key).status, 200);
    const std::string other_bed = nscd::testing::rained_bed_document(30, 6.0, 6);
    EXPECT_TRUE(is_problem(server.post("/beds", other_bed, "application/json", bed_key), 422));
  }
  // The key is in the database: a retry after a restart finds the run.
  TestServer server(0, 64, {}, dir);
  const Reply after = server.post("/runs", kTinyRun.dump(), "application/json", key);
  EXPECT_EQ(after.status, 202);
  EXPECT_EQ(after.document()["id"], id);
  EXPECT_EQ(server.get("/runs").document()["runs"].size(), 3u);
  std::error_code error;
  std::filesystem::remove_all(dir, error);
}

TEST(Server, EveryRouteIsInTheOpenApiDocument) {
  std::ifstream file(GRANULAR_OPENAPI_PATH);
  ASSERT_TRUE(file) << GRANULAR_OPENAPI_PATH;
  std::stringstream text;
  text << file.rdbuf();
  const std::string spec = text.str();
  TestServer server(0);
  ASSERT_FALSE(server.app().routes().empty());
  for (const nscd::http::RouteInfo& route : server.app().routes()) {
    const std::string key = "\n  " + route.template_path + ":\n";
    const std::size_t at = spec.find(key);
    ASSERT_NE(at, std::string::npos) << route.template_path << " is not in openapi.yaml";
    // The method must appear before the next path entry.
    std::size_t end = spec.find("\n  /", at + key.size());
    if (end == std::string::npos) end = spec.find("\ncomponents:", at);
    const std::string method = nscd::http::lower(route.method);
    const std::string block = spec.substr(at, end - at);
    EXPECT_NE(block.find("\n    " + method + ":"), std::string::npos)
        << route.method << " " << route.template_path << " is not in openapi.yaml";
  }
}

TEST(ServerConfig, PrivateReadsNeedAToken) {
  const auto none = [](const std::string&) { return std::optional<std::string>(); };
  const auto line = nscd::app::parse_command_line({"--token", "t", "--reads", "token"}, none);
  ASSERT_TRUE(line.ok()) << line.status().to_string();
  EXPECT_TRUE(line.value().config.private_reads);
  EXPECT_FALSE(nscd::app::parse_command_line({"--token", "t"}, none).value().config.private_reads);
  const auto alone = nscd::app::parse_command_line({"--reads", "token"}, none);
  ASSERT_FALSE(alone.ok());
  EXPECT_EQ(alone.status().errors().front().field, "--reads");
  EXPECT_FALSE(nscd::app::parse_command_line({"--token", "t", "--reads", "closed"}, none).ok());
}

TEST(ServerConfig, TheSlurmExecutorsFlags) {
  const auto env = [](const std::string& name) -> std::optional<std::string> {
    if (name == "GRANULAR_SLURM_ACCOUNT") return "physics";
    return std::nullopt;
  };
  auto line = nscd::app::parse_command_line(
      {"--executor", "slurm", "--slurm-partition=batch", "--slurm-time", "2:00:00", "--slurm-mem",
       "2G", "--slurm-program", "/opt/bin/granular", "--slurm-poll-ms", "500"},
      env);
  ASSERT_TRUE(line.ok()) << line.status().to_string();
  const nscd::app::ServerConfig& config = line.value().config;
  EXPECT_EQ(config.executor, "slurm");
  EXPECT_EQ(config.slurm.partition, "batch");
  EXPECT_EQ(config.slurm.account, "physics");
  EXPECT_EQ(config.slurm.time_limit, "2:00:00");
  EXPECT_EQ(config.slurm.memory, "2G");
  EXPECT_EQ(config.slurm.granular_program, "/opt/bin/granular");
  EXPECT_EQ(config.slurm.poll_interval, std::chrono::milliseconds(500));
  const auto none = [](const std::string&) { return std::optional<std::string>(); };
  EXPECT_EQ(nscd::app::parse_command_line({}, none).value().config.executor, "pool");
  const auto bad = nscd::app::parse_command_line({"--executor", "kubernetes"}, none);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().errors()[0].field, "--executor");
  EXPECT_FALSE(nscd::app::parse_command_line({"--slurm-poll-ms", "0"}, none).ok());
}

TEST(ServerConfig, FlagsOverrideTheEnvironment) {
  const auto env = [](const std::string& name) -> std::optional<std::string> {
    if (name == "GRANULAR_PORT") return "9000";
    if (name == "GRANULAR_WORKERS") return "3";
    if (name == "GRANULAR_TOKEN") return "t";
    return std::nullopt;
  };
  auto line =
      nscd::app::parse_command_line({"--port", "0", "--data=/tmp/x", "--queue-limit", "5"}, env);
  ASSERT_TRUE(line.ok()) << line.status().to_string();
  const nscd::app::ServerConfig& config = line.value().config;
  EXPECT_EQ(config.port, 0);
  EXPECT_EQ(config.workers, 3);
  EXPECT_EQ(config.token, "t");
  EXPECT_EQ(config.queue_limit, 5);
  EXPECT_EQ(config.data_dir, "/tmp/x");
  EXPECT_EQ(config.host, "127.0.0.1");
  EXPECT_EQ(config.web_dir, "web");

  const auto none = [](const std::string&) { return std::optional<std::string>(); };
  EXPECT_TRUE(nscd::app::parse_command_line({"--help"}, none).value().help);
  EXPECT_FALSE(nscd::app::parse_command_line({"--port", "70000"}, none).ok());
  EXPECT_FALSE(nscd::app::parse_command_line({"--workers"}, none).ok());
  EXPECT_FALSE(nscd::app::parse_command_line({"--colour", "red"}, none).ok());
  EXPECT_EQ(
      nscd::app::parse_command_line({"--max-disk", "5000"}, none).value().config.max_disk_bytes,
      5000u);
  EXPECT_EQ(nscd::app::parse_command_line({"--max-disk=2G"}, none).value().config.max_disk_bytes,
            std::uintmax_t{2} << 30);
  for (const char* bad : {"", "0", "-5", "12X", "1.5G", "G", "99999999999T", "5 M"}) {
    const auto refused = nscd::app::parse_command_line({"--max-disk", bad}, none);
    ASSERT_FALSE(refused.ok()) << bad;
    EXPECT_EQ(refused.status().errors()[0].field, "--max-disk") << bad;
  }
  const auto bad_env = [](const std::string& name) -> std::optional<std::string> {
    if (name == "GRANULAR_PORT") return "http";
    return std::nullopt;
  };
  const auto failed = nscd::app::parse_command_line({}, bad_env);
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.status().errors()[0].field, "GRANULAR_PORT");
}

}  // namespace
