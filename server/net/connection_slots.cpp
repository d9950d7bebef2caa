#include "net/connection_slots.h"

namespace frameless::net {

ConnectionSlots::Slot ConnectionSlots::take(const std::string& address, Refusal* why) {
  Refusal refusal = Refusal::none;
  auto it = per_address_.find(address);
  if (open_ >= max_total_) refusal = Refusal::total;
  else if (it != per_address_.end() && it->second >= max_per_address_) refusal = Refusal::per_address;
  if (why) *why = refusal;
  if (refusal != Refusal::none) return {};
  ++open_;
  ++per_address_[address];
  return Slot(this, address);
}

size_t ConnectionSlots::open_from(const std::string& address) const {
  auto it = per_address_.find(address);
  return it == per_address_.end() ? 0 : it->second;
}

void ConnectionSlots::Slot::release() {
  if (!owner_) return;
  --owner_->open_;
  auto it = owner_->per_address_.find(address_);
  if (--it->second == 0) owner_->per_address_.erase(it);
  owner_ = nullptr;
}

}  // namespace frameless::net
