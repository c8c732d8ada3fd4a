// SPDX-License-Identifier: MIT
// The HTTP server: [http] configuration, layers, metrics text, and every endpoint of a running daemon
// (status codes, content types, a PNG and a JPEG that decode, metrics lines), bad requests of every kind,
// the token, the connection limit; the TCP stream keeps serving throughout.
#include "daemon.hpp"
#include "daemon_test_util.hpp"
#include "edge_vis.hpp"
#include "http_metrics.hpp"
#include "http_render.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <map>
#include <poll.h>
#include <thread>

using namespace rfcam;
using namespace rfcam::daemon;

namespace {

struct Reply {
    int status = 0;
    std::map<std::string, std::string> headers; // lower-case names
    std::string body;
    bool closed = false; // the server closed the connection after the reply
    [[nodiscard]] std::string header(const std::string& name) const {
        const auto it = headers.find(name);
        return it == headers.end() ? std::string() : it->second;
    }
};

/// Sends raw bytes to the HTTP port and reads the reply; the connection is
/// left for the server to close (HTTP/1.1 keep-alive unless it decides otherwise).
Reply raw_http(int port, const std::string& request, int wait_ms = 3000) {
    Reply r;
    const int fd = dtest::raw_connect(port);
    REQUIRE(fd >= 0);
    REQUIRE(::send(fd, request.data(), request.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(request.size()));
    std::string in;
    char buf[65536];
    std::size_t want = std::string::npos; // bytes of header + body once the length is known
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(wait_ms);
    while (std::chrono::steady_clock::now() < deadline) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) {
            if (want != std::string::npos && in.size() >= want) break; // complete, the connection kept open
            continue;
        }
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n <= 0) {
            r.closed = true;
            break;
        }
        in.append(buf, static_cast<std::size_t>(n));
        const std::size_t end = in.find("\r\n\r\n");
        if (end != std::string::npos && want == std::string::npos) {
            const std::size_t cl = in.find("Content-Length: ");
            if (cl != std::string::npos && cl < end) want = end + 4 + std::stoul(in.substr(cl + 16));
        }
    }
    ::close(fd);
    const std::size_t end = in.find("\r\n\r\n");
    if (in.size() < 12 || end == std::string::npos) return r;
    r.status = std::stoi(in.substr(9, 3));
    std::size_t pos = in.find("\r\n") + 2;
    while (pos < end) {
        const std::size_t eol = in.find("\r\n", pos);
        const std::string line = in.substr(pos, eol - pos);
        const std::size_t colon = line.find(':');
        if (colon != std::string::npos) {
            std::string k = line.substr(0, colon);
            for (char& ch : k) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
            r.headers[k] = line.substr(line.find_first_not_of(' ', colon + 1));
        }
        pos = eol + 2;
    }
    r.body = in.substr(end + 4);
    return r;
}

Reply get(int port, const std::string& path, const std::string& headers = "") {
    return raw_http(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" + headers + "\r\n");
}

std::string parse(const std::string& text, DaemonConfig& c) {
    return parse_daemon_config(text, "t.toml", ".", c);
}

/// The daemon with HTTP on a free port, and the first frame published.
std::unique_ptr<Daemon> start_with_http(const std::string& http = "") {
    auto d = dtest::start_daemon("[http]\nport = 0\n" + http);
    REQUIRE(d->http_port() > 0);
    for (int i = 0; i < 100 && d->health().frames_published == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    REQUIRE(d->health().frames_published > 0);
    return d;
}

/// "\n" + text (appended: GCC 12's -Wrestrict misfires on operator+ with a literal here).
std::string after_newline(const std::string& text) {
    std::string out(1, '\n');
    out += text;
    return out;
}

/// One metric sample's value from a /metrics body ("name{labels} value" lines).
double metric(const std::string& text, const std::string& series) {
    const std::size_t at = text.find(after_newline(series + " "));
    REQUIRE_MESSAGE(at != std::string::npos, series);
    return std::stod(text.substr(at + series.size() + 2));
}

} // namespace

TEST_CASE("http config: defaults, values, errors") {
    DaemonConfig c;
    REQUIRE(parse("", c) == "");
    CHECK(c.http.enabled);
    CHECK_FALSE(c.http.configured);
    CHECK(c.http.bind == "127.0.0.1");
    CHECK(c.http.port == 8080);
    CHECK(c.http.token.empty());
    CHECK(c.http.max_connections == 16);
    CHECK(c.http.max_header_bytes == 8192);

    REQUIRE(parse("[http]\nenabled = false\nbind = \"0.0.0.0\"\nport = 9000\ntoken = \"s3cret\"\nmax_connections = 4\n"
                  "max_header_bytes = 2048\ntimeout_s = 5\njpeg_quality = 70\n",
                  c) == "");
    CHECK(c.http.configured);
    CHECK_FALSE(c.http.enabled);
    CHECK(c.http.bind == "0.0.0.0");
    CHECK(c.http.port == 9000);
    CHECK(c.http.token == "s3cret");
    CHECK(c.http.max_connections == 4);
    CHECK(c.http.max_header_bytes == 2048);
    CHECK(c.http.timeout_s == 5);
    CHECK(c.http.jpeg_quality == 70);

    CHECK(parse("[http]\nport = 70000\n", c) == "t.toml: http.port: must be in 0..65535 (got 70000)");
    CHECK(parse("[http]\nbind = \"localhost\"\n", c) ==
          "t.toml: http.bind: must be an IPv4 address such as \"127.0.0.1\" or \"0.0.0.0\" (got \"localhost\")");
    CHECK(parse("[http]\nprot = 1\n", c) == "t.toml: http.prot: unknown key");
    CHECK(parse("[http]\nenabled = 1\n", c) == "t.toml: http.enabled: must be true or false");
    CHECK(parse("[http]\ntoken = \"a b\"\n", c) == "t.toml: http.token: must be printable ASCII without spaces");
    CHECK(parse("[http]\nmax_connections = 0\n", c) == "t.toml: http.max_connections: must be in 1..1024 (got 0)");
    CHECK(parse("[http]\nmax_header_bytes = 100\n", c) == "t.toml: http.max_header_bytes: must be in 1024..65536 (got 100)");
    CHECK(parse("[http]\nport = 7878\n", c) == "t.toml: http.port: is server.port (7878) on the same address");
    CHECK(parse("http = 3\n", c) == "t.toml: http: must be a table");
}

TEST_CASE("http config: the shipped configurations have [http] on loopback") {
    for (const char* f : {RFCAM_SOURCE_DIR "/config/sim.toml", RFCAM_SOURCE_DIR "/config/rfcamd.toml"}) {
        DaemonConfig c;
        REQUIRE(load_daemon_config(f, c) == "");
        CHECK(c.http.configured);
        CHECK(c.http.enabled);
        CHECK(c.http.bind == "127.0.0.1");
        CHECK(c.http.port == 8080);
    }
}

TEST_CASE("http layers: parsing") {
    unsigned l = 0;
    CHECK(parse_layers("edges,m1,confidence", l) == "");
    CHECK(l == (LAYER_EDGES | LAYER_M1 | LAYER_CONFIDENCE));
    CHECK(parse_layers("m1", l) == "");
    CHECK(l == LAYER_M1);
    CHECK(parse_layers("", l) == "no layer given (edges, m1, confidence)");
    CHECK(parse_layers("edges,,m1", l) == "unknown layer '' (edges, m1, confidence)");
    CHECK(parse_layers("edges,depth", l) == "unknown layer 'depth' (edges, m1, confidence)");
    CHECK(l == 0);
}

TEST_CASE("http metrics: histogram buckets are cumulative, +Inf equals the count") {
    Histogram h({0.001, 0.01});
    for (double v : {0.0005, 0.001, 0.005, 0.5}) h.observe(v);
    std::string out;
    h.write(out, "x_seconds", "help");
    CHECK(out.find("# TYPE x_seconds histogram\n") != std::string::npos);
    CHECK(out.find("x_seconds_bucket{le=\"0.001\"} 2\n") != std::string::npos);
    CHECK(out.find("x_seconds_bucket{le=\"0.01\"} 3\n") != std::string::npos);
    CHECK(out.find("x_seconds_bucket{le=\"+Inf\"} 4\n") != std::string::npos);
    CHECK(out.find("x_seconds_count 4\n") != std::string::npos);
    CHECK(out.find("x_seconds_sum 0.5065\n") != std::string::npos);

    Health health;
    health.count_drop(DropReason::Untagged);
    health.count_drop(DropReason::Untagged);
    HttpMetrics m;
    m.count_response(404);
    m.count_response(299); // not a counted code: "other"
    DaemonGauges g;
    g.healthy = true;
    const std::string text = after_newline(render_metrics(health, m, g));
    CHECK(metric(text, "rfcam_up") == 1);
    CHECK(metric(text, "rfcam_frames_dropped_total{cause=\"untagged\"}") == 2);
    CHECK(metric(text, "rfcam_frames_dropped_total{cause=\"sensor_gap\"}") == 0);
    CHECK(metric(text, "rfcam_http_responses_total{code=\"404\"}") == 1);
    CHECK(metric(text, "rfcam_http_responses_total{code=\"other\"}") == 1);
    CHECK(text.find("# TYPE rfcam_extraction_seconds histogram\n") != std::string::npos);
    CHECK(text.find("# TYPE rfcam_latency_seconds histogram\n") != std::string::npos);
    CHECK(text.find("# TYPE rfcam_tcp_clients_connected gauge\n") != std::string::npos);
}

TEST_CASE("http: the page, STATUS, INFO, metrics, snapshots, the live stream") {
    auto d = start_with_http();
    const int port = d->http_port();

    const Reply page = get(port, "/");
    CHECK(page.status == 200);
    CHECK(page.header("content-type") == "text/html; charset=utf-8");
    CHECK(page.body.find("<canvas id=\"view\"") != std::string::npos);
    // Self-contained: no external script, style or image.
    CHECK(page.body.find("src=\"http") == std::string::npos);
    CHECK(page.body.find("href=\"http") == std::string::npos);
    CHECK(page.body.find("@import") == std::string::npos);

    const Reply status = get(port, "/status");
    CHECK(status.status == 200);
    CHECK(status.header("content-type") == "application/json");
    const auto sj = nlohmann::json::parse(status.body);
    CHECK(sj.at("healthy").get<bool>());
    CHECK(sj.at("frames_published").get<std::uint64_t>() > 0);
    const auto tcp_status = nlohmann::json::parse(d->status_json());
    for (const auto& [k, v] : tcp_status.items()) CHECK_MESSAGE(sj.contains(k), k); // the same document as STATUS

    const Reply info = get(port, "/info");
    CHECK(info.status == 200);
    const auto ij = nlohmann::json::parse(info.body);
    CHECK(ij.at("width") == 320);
    CHECK(ij.at("height") == 240);
    CHECK(ij.at("rig").at("leds").size() == 8);

    const Reply metrics = get(port, "/metrics");
    CHECK(metrics.status == 200);
    CHECK(metrics.header("content-type") == "text/plain; version=0.0.4; charset=utf-8");
    const std::string mt = after_newline(metrics.body);
    CHECK(metric(mt, "rfcam_up") == 1);
    CHECK(metric(mt, "rfcam_frames_published_total") > 0);
    CHECK(metric(mt, "rfcam_extraction_seconds_count") > 0);
    CHECK(metric(mt, "rfcam_latency_seconds_count") > 0);
    CHECK(metric(mt, "rfcam_http_responses_total{code=\"200\"}") >= 3);
    CHECK(metric(mt, "rfcam_http_connections_open") >= 1);
    CHECK(metric(mt, "rfcam_tcp_clients_connected") == 0);
    CHECK(metric(mt, "rfcam_mcu_link_up") == 1);
    // Every sample line belongs to a family declared with # TYPE before it.
    {
        std::istringstream lines(metrics.body);
        std::string line, family;
        int samples = 0;
        while (std::getline(lines, line)) {
            if (line.rfind("# TYPE ", 0) == 0) {
                family = line.substr(7, line.find(' ', 7) - 7);
                continue;
            }
            if (line.empty() || line[0] == '#') continue;
            CHECK_MESSAGE(line.rfind(family, 0) == 0, line);
            const std::string value = line.substr(line.rfind(' ') + 1);
            CHECK_MESSAGE(std::isfinite(std::stod(value)), line);
            ++samples;
        }
        CHECK(samples > 50);
    }

    // Snapshots: the default layers (edges over the dimmed M1), edges alone, and bad layer lists.
    const Reply snap = get(port, "/snapshot.png");
    CHECK(snap.status == 200);
    CHECK(snap.header("content-type") == "image/png");
    const cv::Mat img = cv::imdecode(std::vector<std::uint8_t>(snap.body.begin(), snap.body.end()), cv::IMREAD_UNCHANGED);
    REQUIRE(!img.empty());
    CHECK(img.cols == 320);
    CHECK(img.rows == 240);
    CHECK(img.channels() == 3);

    const Reply edges = get(port, "/snapshot.png?layers=edges");
    REQUIRE(edges.status == 200);
    const cv::Mat e = cv::imdecode(std::vector<std::uint8_t>(edges.body.begin(), edges.body.end()), cv::IMREAD_COLOR);
    REQUIRE(!e.empty());
    // Edges alone: every pixel black or one of the 8 LEDs' fully saturated hues.
    std::vector<std::array<std::uint8_t, 3>> hues;
    for (const auto& led : ij.at("rig").at("leds")) {
        std::array<std::uint8_t, 3> rgb{};
        hue_to_rgb(led.at("hue_deg").get<double>(), rgb.data());
        hues.push_back(rgb);
    }
    int edge_pixels = 0, other = 0;
    for (int y = 0; y < e.rows; ++y)
        for (int x = 0; x < e.cols; ++x) {
            const cv::Vec3b bgr = e.at<cv::Vec3b>(y, x);
            if (bgr == cv::Vec3b(0, 0, 0)) continue;
            bool led = false;
            for (const auto& h : hues) led |= bgr[2] == h[0] && bgr[1] == h[1] && bgr[0] == h[2];
            (led ? edge_pixels : other)++;
        }
    CHECK(edge_pixels > 100);
    CHECK(other == 0);

    const Reply conf = get(port, "/snapshot.png?layers=edges,m1,confidence");
    CHECK(conf.status == 200);
    CHECK(conf.header("content-type") == "image/png");
    const Reply bad_layer = get(port, "/snapshot.png?layers=edges,depth");
    CHECK(bad_layer.status == 400);
    CHECK(bad_layer.body == "400 layers: unknown layer 'depth' (edges, m1, confidence)\n");
    CHECK(bad_layer.closed);

    // The live stream: multipart JPEG parts, newer frame ids, each decodes at the frame's size.
    // (HTTP/1.0: the body is not chunked, the parts follow each other as they are.)
    {
        const int fd = dtest::raw_connect(port);
        REQUIRE(fd >= 0);
        const std::string req = "GET /stream HTTP/1.0\r\nHost: x\r\n\r\n";
        REQUIRE(::send(fd, req.data(), req.size(), MSG_NOSIGNAL) > 0);
        std::string in;
        char buf[65536];
        int parts = 0;
        std::uint64_t last_id = 0;
        std::size_t pos = std::string::npos;
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
        while (parts < 4 && std::chrono::steady_clock::now() < deadline) {
            const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
            if (n <= 0) break;
            in.append(buf, static_cast<std::size_t>(n));
            if (pos == std::string::npos) {
                const std::size_t h = in.find("\r\n\r\n");
                if (h == std::string::npos) continue;
                CHECK(in.rfind("HTTP/1.1 200", 0) == 0); // the server's version, answering a 1.0 request
                CHECK(in.find("Content-Type: multipart/x-mixed-replace; boundary=rfcamframe\r\n") < h);
                pos = h + 4;
            }
            for (;;) {
                if (in.size() < pos + 14) break;
                REQUIRE(in.compare(pos, 14, "--rfcamframe\r\n") == 0);
                const std::size_t he = in.find("\r\n\r\n", pos);
                if (he == std::string::npos) break;
                const std::string head = in.substr(pos, he - pos);
                const std::size_t cl = head.find("Content-Length: ");
                REQUIRE(cl != std::string::npos);
                const std::size_t len = std::stoul(head.substr(cl + 16));
                if (in.size() < he + 4 + len + 2) break;
                const std::size_t idp = head.find("X-Frame-Id: ");
                REQUIRE(idp != std::string::npos);
                const std::uint64_t id = std::stoull(head.substr(idp + 12));
                CHECK(id > last_id);
                last_id = id;
                CHECK(head.find("Content-Type: image/jpeg") != std::string::npos);
                CHECK(head.find("X-Latency-Ms: ") != std::string::npos);
                const std::vector<std::uint8_t> jpeg(in.begin() + static_cast<std::ptrdiff_t>(he + 4),
                                                     in.begin() + static_cast<std::ptrdiff_t>(he + 4 + len));
                const cv::Mat j = cv::imdecode(jpeg, cv::IMREAD_COLOR);
                REQUIRE(!j.empty());
                CHECK(j.cols == 320);
                CHECK(j.rows == 240);
                CHECK(in.compare(he + 4 + len, 2, "\r\n") == 0);
                ++parts;
                pos = he + 4 + len + 2;
            }
        }
        ::close(fd);
        CHECK(parts >= 4);
    }
    const std::string after = after_newline(get(port, "/metrics").body);
    CHECK(metric(after, "rfcam_http_live_frames_encoded_total") >= 4);
    CHECK(metric(after, "rfcam_http_snapshots_encoded_total") >= 3);
}

TEST_CASE("http: bad requests get a 4xx and the connection closes - nothing else is affected") {
    auto d = start_with_http("max_header_bytes = 2048\n");
    const int port = d->http_port();
    // A TCP subscriber throughout.
    proto::StreamClient sub;
    REQUIRE(sub.connect("127.0.0.1", d->port()) == "");
    std::vector<std::uint8_t> opts;
    proto::put_frame_options(opts, {proto::ENC_RLE, 0, proto::ENC_RAW});
    sub.send(proto::SUBSCRIBE, opts);

    struct Case {
        std::string request;
        int status;
    };
    const std::string big(3000, 'a');
    const std::vector<Case> cases = {
        {"GARBAGE\r\n\r\n", 400},
        {std::string("\x00\x01\x02\xff\r\n\r\n", 8), 400},
        {"GET /\r\n\r\n", 400},                                   // HTTP/0.9
        {"GET / HTTP/1.1\r\n\r\n", 400},                          // no Host
        {"GET / HTTP/1.1\r\nHost x\r\n\r\n", 400},                // header without a colon
        {"G\x01T / HTTP/1.1\r\nHost: x\r\n\r\n", 400},
        {"GET /nope HTTP/1.1\r\nHost: x\r\n\r\n", 404},
        {"GET /status/ HTTP/1.1\r\nHost: x\r\n\r\n", 404},
        {"POST /status HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n\r\n{}", 405},
        {"DELETE / HTTP/1.1\r\nHost: x\r\n\r\n", 405},
        {"GET /status HTTP/1.1\r\nHost: x\r\nX-Big: " + big + "\r\n\r\n", 431},   // over http.max_header_bytes
        {"GET /status HTTP/1.1\r\nHost: x\r\nX-Big: " + big + big + big + "\r\n\r\n", 431},
        {"GET /" + big + " HTTP/1.1\r\nHost: x\r\n\r\n", 431},   // request line over the limit
    };
    for (const Case& c : cases) {
        const Reply r = raw_http(port, c.request);
        CHECK_MESSAGE(r.status == c.status, c.request.substr(0, 40));
        CHECK_MESSAGE(r.closed, c.request.substr(0, 40)); // closed although HTTP/1.1 keeps connections by default
    }
    const Reply nope = get(port, "/nope");
    CHECK(nope.body == "404 not found: /nope (/, /stream, /snapshot.png, /status, /info, /metrics)\n");
    CHECK(nope.header("connection") == "close");
    const Reply post = raw_http(port, "POST / HTTP/1.1\r\nHost: x\r\n\r\n");
    CHECK(post.header("allow") == "GET, HEAD");

    // A good request still works, keep-alive kept for it; the subscriber kept its frames.
    const Reply ok = raw_http(port, "GET /status HTTP/1.1\r\nHost: x\r\n\r\n", 1000);
    CHECK(ok.status == 200);
    CHECK_FALSE(ok.closed);
    const std::uint64_t before = d->health().frames_sent;
    proto::Message m;
    REQUIRE(sub.read(m, 3000) == ""); // the SUBSCRIBE's OK
    CHECK(m.header.type == proto::OK);
    for (int i = 0; i < 5; ++i) {
        REQUIRE(sub.read(m, 3000) == "");
        CHECK(m.header.type == proto::EDGE_FRAME);
    }
    CHECK(d->health().frames_sent > before);
    const std::string mt = after_newline(get(port, "/metrics").body);
    // (400s that libmicrohttpd makes itself, for a header line it cannot parse, are not counted.)
    CHECK(metric(mt, "rfcam_http_responses_total{code=\"400\"}") >= 4);
    CHECK(metric(mt, "rfcam_http_responses_total{code=\"404\"}") >= 3);
    CHECK(metric(mt, "rfcam_http_responses_total{code=\"431\"}") >= 3);
}

TEST_CASE("http: the token (Bearer or Basic password), the connection limit") {
    auto d = start_with_http("token = \"s3cret\"\nmax_connections = 2\n");
    const int port = d->http_port();
    const Reply none = get(port, "/status");
    CHECK(none.status == 401);
    CHECK(none.header("www-authenticate").rfind("Basic realm=\"rfcam\"", 0) == 0);
    CHECK(none.closed);
    CHECK(get(port, "/status", "Authorization: Bearer wrong\r\n").status == 401);
    CHECK(get(port, "/status", "Authorization: Bearer s3cre\r\n").status == 401);
    CHECK(get(port, "/status", "Authorization: Bearer s3cret\r\n").status == 200);
    CHECK(get(port, "/", "Authorization: Basic YW55OnMzY3JldA==\r\n").status == 200);  // any:s3cret
    CHECK(get(port, "/", "Authorization: Basic YW55Ondyb25n\r\n").status == 401);      // any:wrong
    CHECK(get(port, "/", "Authorization: Basic !!!\r\n").status == 401);

    // Two live streams fill the limit; a third connection is answered 503 and closed.
    std::vector<int> streams;
    for (int i = 0; i < 2; ++i) {
        const int fd = dtest::raw_connect(port);
        const std::string req = "GET /stream HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer s3cret\r\n\r\n";
        REQUIRE(::send(fd, req.data(), req.size(), MSG_NOSIGNAL) > 0);
        char b[256];
        REQUIRE(::recv(fd, b, sizeof b, 0) > 0); // its reply has started
        streams.push_back(fd);
    }
    const Reply busy = get(port, "/status", "Authorization: Bearer s3cret\r\n");
    CHECK(busy.status == 503);
    CHECK(busy.closed);
    for (int fd : streams) ::close(fd);
    // Closed streams free their slots (at the latest when the next frame finds them gone).
    int status = 0;
    for (int i = 0; i < 40 && status != 200; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        status = get(port, "/status", "Authorization: Bearer s3cret\r\n").status;
    }
    CHECK(status == 200);
}

TEST_CASE("http: off when disabled - a configured port in use is a start error - the default one is not") {
    {
        auto d = dtest::start_daemon("[http]\nenabled = false\n");
        CHECK(d->http_port() == 0);
    }
    auto first = start_with_http();
    const int taken = first->http_port();
    {
        DaemonConfig c;
        REQUIRE(parse_daemon_config(dtest::sim_config(320, 240, 20.0, 0, "[http]\nport = " + std::to_string(taken) + "\n"),
                                    "test.toml", ".", c) == "");
        REQUIRE(load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", c.rig) == "");
        c.log_level = "off";
        Daemon d(std::move(c));
        CHECK(d.start() < 0);
        CHECK(d.error() == "http: cannot listen on 127.0.0.1:" + std::to_string(taken) + ": Address already in use");
    }
    {
        DaemonConfig c;
        REQUIRE(parse_daemon_config(dtest::sim_config(320, 240, 20.0, 0), "test.toml", ".", c) == "");
        REQUIRE(load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", c.rig) == "");
        c.http.port = taken; // as if it were the default port, taken by another daemon
        c.log_level = "off";
        Daemon d(std::move(c));
        REQUIRE(d.start() == 0);
        CHECK(d.http_port() == 0);
    }
}

TEST_CASE("json: the client reads numbers by key through a JSON parser") {
    const std::string info = R"({"protocol": 1, "width": 640, "rig": {"name": "r", "leds": [{"angle_deg": 0.0, "hue_deg": 10.5},
                                 {"angle_deg": 45, "hue_deg": 55.5}]}, "labels": "\"angle_deg\": 99"})";
    CHECK(proto::json_number(info, "width", -1) == 640);
    CHECK(proto::json_number(info, "height", -1) == -1);
    CHECK(proto::json_numbers(info, "hue_deg") == std::vector<double>{10.5, 55.5});
    // A key quoted inside a string value is text, not a key.
    CHECK(proto::json_numbers(info, "angle_deg") == std::vector<double>{0.0, 45.0});
    CHECK(proto::json_number("{\"name\": \"x\"}", "name", -2) == -2); // not a number
    CHECK(proto::json_number("not json {\"width\": 3}", "width", -3) == -3);
    CHECK(proto::json_numbers("{\"width\": 3", "width").empty()); // truncated
}

TEST_CASE("json: INFO and STATUS keep their fields") {
    auto d = start_with_http();
    const Reply info = get(d->http_port(), "/info");
    const auto ij = nlohmann::ordered_json::parse(info.body);
    std::vector<std::string> keys;
    for (const auto& [k, v] : ij.items()) keys.push_back(k);
    CHECK(keys == std::vector<std::string>{"protocol", "daemon_version", "width", "height", "fps", "camera", "extractor",
                                           "mcu", "rig", "labels", "noise_curve", "average_pairs", "noise_correlated",
                                           "ring_chroma", "colour_matrix", "colour_matrix_values"});
    CHECK(ij["ring_chroma"] == 1.0);
    CHECK(ij["colour_matrix"] == "none reported"); // the virtual rig's plain sensor
    CHECK(ij["rig"]["leds"][1]["hue_deg"] == 45.0);
    const auto sj = nlohmann::ordered_json::parse(d->status_json());
    keys.clear();
    for (const auto& [k, v] : sj.items()) keys.push_back(k);
    CHECK(keys == std::vector<std::string>{"uptime_s", "healthy", "last_frame_age_ms", "stall_ms", "stall_limit_ms",
                                           "frames_captured", "frames_tagged", "dropped_total", "dropped", "pairs",
                                           "pairs_stale", "pattern_repeats", "pairs_skipped_busy", "frames_published",
                                           "extraction_ms", "camera", "clients", "mcu", "gpio", "picking",
                                           "pairs_averaged", "average_restarts"});
    CHECK(sj["mcu"]["recoveries_by_cause"].size() == 4);
    CHECK(sj["dropped"].size() == 7);
    // Laid out as the protocol always sent it: "key": value, "key": value.
    CHECK(d->status_json().rfind("{\"uptime_s\": ", 0) == 0);
    CHECK(d->status_json().find("\"healthy\": true, \"last_frame_age_ms\": ") != std::string::npos);
}
