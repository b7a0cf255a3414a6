// palmpick-emulator: the lower computer's firmware core on the host, on a pty.
//   default        the whole board: the host line protocol on the pty, emulated servos behind the core's
//                  Protocol 1.0 bus master (docs/protocol.md)
//   --servos-only  just the emulated Dynamixel bus on the pty (Protocol 1.0), for dynamixel-sdk
// Prints {"port": PATH} as its first stdout line. Control lines on stdin (tests, benchmarks):
//   overload ID | overheat ID | clear ID | unplug MS | faults BYTE_RATE DROP_RATE | reboot | stats | quit
// reboot: the board's processor restarts (a brown-out, a reset): a new controller boots (stopped, no host
// parameters) over servos that keep their positions and torque.
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "bus_stream.hpp"
#include "controller.hpp"
#include "pty_port.hpp"
#include "servo_emu.hpp"

using namespace pp;
using namespace pp::emu;

namespace {

volatile sig_atomic_t g_stop = 0;
uint64_t late_replies_dropped = 0;  // servos-only: replies the emulator was too late to send
bool g_stdin_open = true;
bool g_reboot = false;  // a 'reboot' control line: main() constructs a new controller
void on_signal(int) {
  g_stop = 1;
}

struct ServoSpec {
  int id;
  const ServoModel* model;
  int baud_register;       // -1: the bus baud
  int return_delay_units;  // -1: the configured return delay
};

struct Options {
  std::vector<ServoSpec> servos;
  uint32_t baud = 1000000;
  uint32_t pins = kPaperWiring;  // the [board] wiring the twin's image would be built with
  uint32_t return_delay_us = 0;
  bool servos_only = false;
  std::string link;
  std::string exec_log;
  FaultConfig faults;
};

[[noreturn]] void usage(const char* msg) {
  std::fprintf(
      stderr,
      "palmpick-emulator: %s\nusage: palmpick-emulator [--servo ID:MODEL[:BAUDREG[:RDT]]]... [--baud N]\n"
      "  [--pins N] [--return-delay-us N] [--servos-only] [--link PATH] [--exec-log FILE]\n"
      "  [--byte-error-rate R] [--drop-line-rate R] [--seed S]\n",
      msg);
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value for " + a).c_str());
      return argv[++i];
    };
    if (a == "--servo") {
      std::string v = next();
      ServoSpec s{0, nullptr, -1, -1};
      char model[16] = {};
      int n =
          std::sscanf(v.c_str(), "%d:%15[^:]:%d:%d", &s.id, model, &s.baud_register, &s.return_delay_units);
      if (n < 2 || s.id < 0 || s.id > 253) usage(("bad --servo " + v).c_str());
      s.model = find_model(model);
      if (!s.model) usage(("unknown servo model " + std::string(model)).c_str());
      o.servos.push_back(s);
    } else if (a == "--baud") {
      o.baud = static_cast<uint32_t>(std::strtoul(next().c_str(), nullptr, 10));
      uint8_t reg;
      if (!register_from_baud(o.baud, &reg)) usage("--baud is not a Dynamixel 1.0 rate");
    } else if (a == "--pins") {
      o.pins = static_cast<uint32_t>(std::strtoul(next().c_str(), nullptr, 10));
    } else if (a == "--return-delay-us") {
      o.return_delay_us = static_cast<uint32_t>(std::strtoul(next().c_str(), nullptr, 10));
      if (o.return_delay_us > 508) usage("--return-delay-us must be 0..508");
    } else if (a == "--servos-only") {
      o.servos_only = true;
    } else if (a == "--link") {
      o.link = next();
    } else if (a == "--exec-log") {
      o.exec_log = next();
    } else if (a == "--byte-error-rate") {
      o.faults.byte_error_rate = std::strtod(next().c_str(), nullptr);
    } else if (a == "--drop-line-rate") {
      o.faults.drop_line_rate = std::strtod(next().c_str(), nullptr);
    } else if (a == "--seed") {
      o.faults.seed = static_cast<uint32_t>(std::strtoul(next().c_str(), nullptr, 10));
    } else {
      usage(("unknown option " + a).c_str());
    }
  }
  if (o.servos.empty()) {
    // The paper's arm: waist, shoulder, elbow MX-28 (ids 1-3), wrist AX-12A (id 4).
    o.servos = {{1, find_model("MX-28"), -1, -1},
                {2, find_model("MX-28"), -1, -1},
                {3, find_model("MX-28"), -1, -1},
                {4, find_model("AX-12A"), -1, -1}};
  }
  return o;
}

// The knife gate and the PWM servos of the emulated board: they only record what the core drives.
struct RecordingOut : DigitalOut {
  bool high = false;
  uint64_t on_since = 0;
  uint64_t max_on_us = 0;
  uint32_t switch_ons = 0;
  uint16_t gripper_at_on = 0;
  const uint16_t* gripper_us = nullptr;
  void write(bool h) override {
    const uint64_t t = now_us();
    if (h && !high) {
      on_since = t;
      ++switch_ons;
      gripper_at_on = gripper_us ? *gripper_us : 0;
    }
    if (!h && high && t - on_since > max_on_us) max_on_us = t - on_since;
    high = h;
  }
};
struct RecordingPwm : PwmOut {
  uint16_t us = 0;
  void pulse_us(uint16_t v) override { us = v; }
};

struct ExecLog {
  FILE* f = nullptr;
  uint64_t count = 0;
};
void log_exec(void* ctx, const char* line, size_t len) {
  auto* log = static_cast<ExecLog*>(ctx);
  ++log->count;
  if (log->f) {
    std::fwrite(line, 1, len, log->f);
    std::fputc('\n', log->f);
    std::fflush(log->f);
  }
}

struct Emulator {
  Options opt;
  ServoBus servos;
  PtyPort pty;
  ExecLog exec;
  std::string stdin_buf;
  Emulator(const Options& o) : opt(o), pty(o.link, o.faults) {}

  void add_servos() {
    uint8_t bus_reg = 1;
    register_from_baud(opt.baud, &bus_reg);
    for (const auto& s : opt.servos) {
      const uint8_t breg = s.baud_register >= 0 ? static_cast<uint8_t>(s.baud_register) : bus_reg;
      const uint8_t rdt = s.return_delay_units >= 0 ? static_cast<uint8_t>(s.return_delay_units)
                                                    : static_cast<uint8_t>(opt.return_delay_us / 2);
      servos.add(*s.model, static_cast<uint8_t>(s.id), breg, rdt);
    }
  }

  // Returns false on "quit".
  bool control_line(const std::string& line, Controller* ctl, const RecordingOut* knife) {
    char cmd[16] = {};
    double a = 0, b = 0;
    const int n = std::sscanf(line.c_str(), "%15s %lf %lf", cmd, &a, &b);
    if (n < 1) return true;
    const std::string c = cmd;
    EmulatedServo* s = n >= 2 ? servos.find(static_cast<uint8_t>(a)) : nullptr;
    if (c == "overload" && s) {
      s->inject(dxl::kErrOverload);
    } else if (c == "overheat" && s) {
      s->inject(dxl::kErrOverheating);
    } else if (c == "clear" && s) {
      s->clear_faults();
    } else if (c == "unplug" && n >= 2) {
      pty.unplug(static_cast<uint32_t>(a), now_us());
    } else if (c == "faults" && n >= 3) {
      opt.faults.byte_error_rate = a;
      opt.faults.drop_line_rate = b;
      FaultConfig f = opt.faults;
      // reconfigure in place: the PtyPort keeps its rng
      pty_reconfigure(f);
    } else if (c == "reboot") {
      g_reboot = true;
    } else if (c == "stats") {
      servos.update(now_us());
      std::string pos;
      for (auto& sv : servos.servos()) {
        char tmp[64];
        std::snprintf(tmp, sizeof(tmp), "%s[%d, %d, %d, %d]", pos.empty() ? "" : ", ", sv.id(),
                      sv.reg16(addr::kPresentPosition), sv.reg16(addr::kGoalPosition),
                      sv.reg8(addr::kTorqueEnable));
        pos += tmp;
      }
      std::printf(
          "{\"executed\": %llu, \"corrupted_bytes\": %llu, \"dropped_lines\": %llu, \"bad_lines\": %u, "
          "\"watchdog_holds\": %u, \"holding\": %s, \"knife_on\": %s, \"knife_switch_ons\": %u, "
          "\"knife_max_on_ms\": %.1f, \"gripper_us_at_knife_on\": %u, \"plugged\": %s, "
          "\"late_replies_dropped\": %llu, \"stopped\": %s, "
          "\"servos\": [%s]}\n",
          static_cast<unsigned long long>(exec.count), static_cast<unsigned long long>(pty.corrupted_bytes()),
          static_cast<unsigned long long>(pty.dropped_lines()), ctl ? ctl->bad_lines() : 0u,
          ctl ? ctl->watchdog_holds() : 0u, ctl && ctl->holding() ? "true" : "false",
          knife && knife->high ? "true" : "false", knife ? knife->switch_ons : 0u,
          knife ? knife->max_on_us / 1000.0 : 0.0, knife ? knife->gripper_at_on : 0u,
          pty.plugged() ? "true" : "false", static_cast<unsigned long long>(late_replies_dropped),
          ctl && ctl->stopped() ? "true" : "false", pos.c_str());
      std::fflush(stdout);
    } else if (c == "quit") {
      return false;
    } else {
      std::fprintf(stderr, "palmpick-emulator: unknown control line: %s\n", line.c_str());
    }
    return true;
  }

  void pty_reconfigure(const FaultConfig& f) { pty.set_faults(f); }

  // Reads what stdin holds into the buffer of control lines.
  void read_stdin() {
    char buf[256];
    const ssize_t n = ::read(STDIN_FILENO, buf, sizeof(buf));
    if (n == 0) {
      g_stdin_open = false;  // stdin closed: keep serving until a signal
      return;
    }
    if (n > 0) stdin_buf.append(buf, static_cast<size_t>(n));
  }

  // Runs the buffered control lines up to and including a 'reboot' (which sets g_reboot): the lines after
  // it (a 'stats', say) must meet the new board, so main() boots it before they run. False on "quit".
  bool run_lines(Controller* ctl, const RecordingOut* knife) {
    size_t nl;
    while (!g_reboot && (nl = stdin_buf.find('\n')) != std::string::npos) {
      const std::string line = stdin_buf.substr(0, nl);
      stdin_buf.erase(0, nl + 1);
      if (!control_line(line, ctl, knife)) return false;
    }
    return true;
  }
};

}  // namespace

int main(int argc, char** argv) {
  Options opt = parse(argc, argv);
  prctl(PR_SET_TIMERSLACK, 1UL);  // wire times are tens of microseconds: no 50 us timer slack
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGPIPE, SIG_IGN);
  Emulator emu(opt);
  emu.add_servos();
  if (!emu.pty.open_pty()) {
    std::fprintf(stderr, "palmpick-emulator: cannot create a pty: %s\n", std::strerror(errno));
    return 1;
  }
  if (!opt.exec_log.empty()) {
    emu.exec.f = std::fopen(opt.exec_log.c_str(), "w");
    if (!emu.exec.f) {
      std::fprintf(stderr, "palmpick-emulator: cannot write %s\n", opt.exec_log.c_str());
      return 1;
    }
  }
  std::printf("{\"port\": \"%s\"}\n", emu.pty.public_path().c_str());
  std::fflush(stdout);

  if (opt.servos_only) {
    dxl::Parser parser;
    // Beyond any packet timeout the host uses (dynamixel-sdk: 2 x latency + 2 ms; the hosts drain late
    // bytes).
    constexpr uint64_t kLateReplyUs = 250000;
    uint64_t first_byte_us = 0;
    bool in_packet = false;
    while (!g_stop) {
      pollfd fds[2] = {{emu.pty.fd(), POLLIN, 0}, {g_stdin_open ? STDIN_FILENO : -1, POLLIN, 0}};
      ::poll(fds, 2, 5);
      if (fds[1].revents & (POLLIN | POLLHUP)) {
        if (fds[1].revents & POLLHUP && !(fds[1].revents & POLLIN)) g_stdin_open = false;
        emu.read_stdin();
      }
      bool quit = false;
      do {
        g_reboot = false;  // the bare bus has no board to reboot
        quit = !emu.run_lines(nullptr, nullptr);
      } while (!quit && g_reboot);
      if (quit) break;
      emu.pty.service(now_us());
      const uint32_t line_baud = emu.pty.host_baud() ? emu.pty.host_baud() : opt.baud;
      while (emu.pty.available() > 0) {
        const int c = emu.pty.read();
        if (!in_packet) {
          first_byte_us = now_us();
          in_packet = true;
        }
        const auto r = parser.feed(static_cast<uint8_t>(c));
        if (r == dxl::Parser::kNeedMore) continue;
        in_packet = false;
        std::vector<uint8_t> out;
        uint64_t reply_us = 0;
        const size_t inst_len = dxl::packet_size(parser.packet().n);
        if (r == dxl::Parser::kPacket) {
          const dxl::Packet& pk = parser.packet();
          if (pk.code == dxl::kWrite || pk.code == dxl::kSyncWrite) {
            // Every accepted write, as the hex of its packet: the fault tests compare them with what the host
            // sent.
            uint8_t raw[dxl::packet_size(dxl::kMaxParams)];
            const size_t n = dxl::encode(pk.id, pk.code, pk.params, pk.n, raw, sizeof(raw));
            char hex[2 * sizeof(raw) + 1];
            for (size_t k = 0; k < n; ++k) std::snprintf(hex + 2 * k, 3, "%02X", raw[k]);
            log_exec(&emu.exec, hex, 2 * n);
          }
          reply_us = emu.servos.process(pk, line_baud, &out);
        } else if (r == dxl::Parser::kBadChecksum) {
          reply_us = emu.servos.process_bad_checksum(parser.packet().id, line_baud, &out);
        }
        if (!out.empty()) {
          // The instruction's own wire time, then each reply's return delay and wire time.
          const uint64_t due = first_byte_us + wire_us(inst_len, line_baud) + reply_us;
          if (now_us() > due + kLateReplyUs) {
            // This process was held up (a loaded host): a real servo never answers this late, and the master
            // has timed out; a reply now would be taken as the answer to its next request. Stay silent.
            ++late_replies_dropped;
          } else {
            sleep_until_us(due);
            emu.pty.write(out.data(), out.size());
          }
        }
      }
      emu.servos.update(now_us());
    }
    return 0;
  }

  EmuBusStream bus(emu.servos, opt.baud);
  MonotonicClock clock;
  RecordingOut knife;
  RecordingPwm twist, gripper;
  knife.gripper_us = &gripper.us;
  BoardIo io{emu.pty, bus, nullptr, clock, knife, twist, gripper, opt.baud};
  std::optional<Controller> ctl;
  auto boot = [&]() {
    knife.write(false);  // a processor reset drops every output
    ctl.emplace(io, opt.pins);
    ctl->set_exec_hook(log_exec, &emu.exec);
    ctl->begin();
  };
  boot();
  while (!g_stop) {
    pollfd fds[2] = {{emu.pty.fd(), POLLIN, 0}, {g_stdin_open ? STDIN_FILENO : -1, POLLIN, 0}};
    ::poll(fds, 2, 2);
    if (fds[1].revents & (POLLIN | POLLHUP)) {
      if (fds[1].revents & POLLHUP && !(fds[1].revents & POLLIN)) g_stdin_open = false;
      emu.read_stdin();
    }
    bool quit = false;
    for (;;) {
      if (!emu.run_lines(&*ctl, &knife)) {
        quit = true;
        break;
      }
      if (!g_reboot) break;
      g_reboot = false;
      boot();
    }
    if (quit) break;
    emu.pty.service(now_us());
    // Run the loop until the host's bytes are consumed (poll() handles one line per call, like loop()).
    do {
      ctl->poll();
    } while (emu.pty.available() > 0);
  }
  knife.write(false);
  return 0;
}
