#pragma once
// Zstandard contexts that live as long as the thread that made them: making one per call costs
// more than compressing a small delta.

#include <zstd.h>

namespace frameless {

struct ZstdCompressor {
  ZSTD_CCtx* context = ZSTD_createCCtx();
  ~ZstdCompressor() { ZSTD_freeCCtx(context); }
  static ZSTD_CCtx* of_this_thread() {
    thread_local ZstdCompressor compressor;
    return compressor.context;
  }
};

struct ZstdDecompressor {
  ZSTD_DCtx* context = ZSTD_createDCtx();
  ~ZstdDecompressor() { ZSTD_freeDCtx(context); }
  static ZSTD_DCtx* of_this_thread() {
    thread_local ZstdDecompressor decompressor;
    return decompressor.context;
  }
};

}  // namespace frameless
