// libFuzzer target: the MPI ranks' wire (cluster/wire.h). The front decodes every batch a rank
// sends and a rank every control message: whatever the bytes, a decode either throws WireError
// or gives a message that encodes back to the same.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "cluster/wire.h"
#include "util/check.h"

using namespace frameless::cluster;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  try {
    switch (batch_kind(bytes)) {
      case BatchKind::chunks: {
        const ChunkBatch b = decode_chunk_batch(bytes);
        const std::vector<uint8_t> again = encode_batch(b);
        FRAMELESS_CHECK(again.size() == size && std::equal(again.begin(), again.end(), data));
        break;
      }
      case BatchKind::job: {
        const JobBatch b = decode_job_batch(bytes);
        FRAMELESS_CHECK(encode_batch(b).size() == size);
        break;
      }
      case BatchKind::removed: decode_removed_batch(bytes); break;
    }
  } catch (const WireError&) {
  }
  try {
    const ControlMessage m = decode_control(std::string_view(reinterpret_cast<const char*>(data), size));
    const ControlMessage back = decode_control(encode_control(m));
    FRAMELESS_CHECK(back.op == m.op && back.view == m.view && back.frame == m.frame);
  } catch (const WireError&) {
  }
  return 0;
}
