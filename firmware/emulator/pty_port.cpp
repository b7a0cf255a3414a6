#include "pty_port.hpp"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include "servo_emu.hpp"

namespace pp::emu {

PtyPort::PtyPort(const std::string& link_path, const FaultConfig& faults)
    : link_(link_path), faults_(faults), rng_(faults.seed) {}

PtyPort::~PtyPort() {
  close_pty();
  if (!link_.empty()) unlink(link_.c_str());
}

bool PtyPort::open_pty() {
  master_ = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0) return false;
  const char* name = ptsname(master_);
  if (!name) return false;
  slave_ = name;
  slave_fd_ = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (slave_fd_ < 0) return false;
  termios t;
  if (tcgetattr(slave_fd_, &t) == 0) {
    cfmakeraw(&t);  // no echo, no line discipline: a byte is a byte
    tcsetattr(slave_fd_, TCSANOW, &t);
  }
  if (!link_.empty()) {
    const std::string tmp = link_ + ".tmp";
    unlink(tmp.c_str());
    if (symlink(slave_.c_str(), tmp.c_str()) != 0 || rename(tmp.c_str(), link_.c_str()) != 0) return false;
  }
  plugged_ = true;
  return true;
}

void PtyPort::close_pty() {
  if (master_ >= 0) ::close(master_);
  if (slave_fd_ >= 0) ::close(slave_fd_);
  master_ = slave_fd_ = -1;
}

uint8_t PtyPort::maybe_corrupt(uint8_t b) {
  if (faults_.byte_error_rate > 0 && uni_(rng_) < faults_.byte_error_rate) {
    ++corrupted_;
    return static_cast<uint8_t>(b ^ (1u << (rng_() % 8)));
  }
  return b;
}

void PtyPort::pump() {
  if (master_ < 0) return;
  uint8_t buf[512];
  for (;;) {
    const ssize_t n = ::read(master_, buf, sizeof(buf));
    if (n <= 0) break;
    if (!plugged_) continue;  // a pulled cable: the bytes never arrive
    if (rx_pos_ > 0 && rx_pos_ == rx_.size()) {
      rx_.clear();
      rx_pos_ = 0;
    }
    for (ssize_t i = 0; i < n; ++i) {
      uint8_t b = buf[i];
      if (at_line_start_ && faults_.drop_line_rate > 0) {
        dropping_line_ = uni_(rng_) < faults_.drop_line_rate;
        if (dropping_line_) ++dropped_;
      }
      at_line_start_ = (b == '\n');
      if (dropping_line_) continue;
      rx_.push_back(maybe_corrupt(b));
    }
  }
}

int PtyPort::available() {
  pump();
  return static_cast<int>(rx_.size() - rx_pos_);
}

int PtyPort::read() {
  if (rx_pos_ >= rx_.size()) return -1;
  return rx_[rx_pos_++];
}

size_t PtyPort::write(const uint8_t* data, size_t len) {
  if (master_ < 0 || !plugged_) return len;
  uint8_t buf[512];
  size_t done = 0;
  while (done < len) {
    size_t k = 0;
    for (; k < sizeof(buf) && done + k < len; ++k) buf[k] = maybe_corrupt(data[done + k]);
    size_t off = 0;
    while (off < k) {
      const ssize_t n = ::write(master_, buf + off, k - off);
      if (n > 0) {
        off += static_cast<size_t>(n);
      } else if (n < 0 && errno != EAGAIN && errno != EINTR) {
        return len;  // nobody listening: like a UART with no cable, the bytes are gone
      } else {
        usleep(100);
      }
    }
    done += k;
  }
  return len;
}

uint32_t PtyPort::host_baud() const {
  if (slave_fd_ < 0) return 0;
  termios t;
  if (tcgetattr(slave_fd_, &t) != 0) return 0;
  switch (cfgetospeed(&t)) {
    case B9600:
      return 9600;
    case B19200:
      return 19200;
    case B38400:
      return 38400;
    case B57600:
      return 57600;
    case B115200:
      return 115200;
    case B230400:
      return 230400;
    case B460800:
      return 460800;
    case B500000:
      return 500000;
    case B576000:
      return 576000;
    case B921600:
      return 921600;
    case B1000000:
      return 1000000;
    default:
      return 0;
  }
}

void PtyPort::unplug(uint32_t ms, uint64_t now) {
  plugged_ = false;
  replug_at_ = now + static_cast<uint64_t>(ms) * 1000ull;
  rx_.clear();
  rx_pos_ = 0;
  if (!link_.empty()) {
    // The device node disappears: the host's open file gets EIO, its path no longer resolves.
    unlink(link_.c_str());
    close_pty();
  }
}

void PtyPort::service(uint64_t now) {
  if (plugged_ || now < replug_at_) return;
  if (!link_.empty()) {
    open_pty();
  }
  plugged_ = true;
  at_line_start_ = true;
  dropping_line_ = false;
}

}  // namespace pp::emu
