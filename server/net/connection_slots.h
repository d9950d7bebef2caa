#pragma once
// Counts open connections, in total and per client address, and refuses one past either limit.
// A Slot is the right to one connection: it gives itself back when destroyed, so whichever way
// a connection ends (closed, failed, dropped at shutdown), its count goes down exactly once.
// Network thread only.

#include <cstddef>
#include <map>
#include <string>

namespace frameless::net {

class ConnectionSlots {
 public:
  ConnectionSlots(size_t max_total, size_t max_per_address) : max_total_(max_total), max_per_address_(max_per_address) {}
  ConnectionSlots(const ConnectionSlots&) = delete;
  ConnectionSlots& operator=(const ConnectionSlots&) = delete;

  class Slot {
   public:
    Slot() = default;
    Slot(Slot&& o) noexcept : owner_(o.owner_), address_(std::move(o.address_)) { o.owner_ = nullptr; }
    Slot& operator=(Slot&& o) noexcept {
      if (this != &o) {
        release();
        owner_ = o.owner_;
        address_ = std::move(o.address_);
        o.owner_ = nullptr;
      }
      return *this;
    }
    ~Slot() { release(); }
    explicit operator bool() const { return owner_ != nullptr; }

   private:
    friend class ConnectionSlots;
    Slot(ConnectionSlots* owner, std::string address) : owner_(owner), address_(std::move(address)) {}
    void release();
    ConnectionSlots* owner_ = nullptr;
    std::string address_;
  };

  enum class Refusal { none, total, per_address };
  // A slot for one more connection from `address`, or an empty one and why not.
  Slot take(const std::string& address, Refusal* why = nullptr);

  size_t open() const { return open_; }
  size_t open_from(const std::string& address) const;
  size_t max_total() const { return max_total_; }
  size_t max_per_address() const { return max_per_address_; }

 private:
  size_t max_total_, max_per_address_;
  size_t open_ = 0;
  std::map<std::string, size_t> per_address_;
};

}  // namespace frameless::net
