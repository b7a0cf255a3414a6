// The emulator's end of a pseudo-terminal: the host opens the slave (/dev/pts/N) with pyserial exactly as
// it would open the board's /dev/ttyACM0. Faults are injected here, on the wire: byte errors (one random bit
// flipped per hit), dropped lines, and a pulled cable (bytes lost, or with a link path the device vanishes
// and comes back as a new pty, like a USB re-plug behind a /dev/serial/by-id symlink).
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "hal.hpp"

namespace pp::emu {

struct FaultConfig {
  double byte_error_rate = 0;  // per byte, both directions
  double drop_line_rate = 0;   // per host line
  uint32_t seed = 1;
};

class PtyPort : public ByteStream {
 public:
  PtyPort(const std::string& link_path, const FaultConfig& faults);
  ~PtyPort() override;
  bool open_pty();  // creates the pty (and the symlink); false on failure
  const std::string& slave_path() const { return slave_; }
  const std::string& public_path() const { return link_.empty() ? slave_ : link_; }
  int fd() const { return master_; }
  // Pulls bytes from the pty into the receive buffer (non-blocking).
  void pump();
  int available() override;
  int read() override;
  size_t write(const uint8_t* data, size_t len) override;
  // The baud rate the host set on its end (termios), 0 if unknown.
  uint32_t host_baud() const;
  void unplug(uint32_t ms, uint64_t now_us);
  void service(uint64_t now_us);  // re-plugs when the time is up
  bool plugged() const { return plugged_; }
  void set_faults(const FaultConfig& f) {
    faults_.byte_error_rate = f.byte_error_rate;
    faults_.drop_line_rate = f.drop_line_rate;
  }
  uint64_t corrupted_bytes() const { return corrupted_; }
  uint64_t dropped_lines() const { return dropped_; }

 private:
  void close_pty();
  uint8_t maybe_corrupt(uint8_t b);
  std::string link_;
  std::string slave_;
  int master_ = -1;
  int slave_fd_ = -1;  // held open so the master never sees a hang-up when the host closes its end
  std::vector<uint8_t> rx_;
  size_t rx_pos_ = 0;
  FaultConfig faults_;
  std::mt19937 rng_;
  std::uniform_real_distribution<double> uni_{0.0, 1.0};
  bool dropping_line_ = false;
  bool at_line_start_ = true;
  bool plugged_ = true;
  uint64_t replug_at_ = 0;
  uint64_t corrupted_ = 0;
  uint64_t dropped_ = 0;
};

}  // namespace pp::emu
