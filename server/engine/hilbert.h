#pragma once
// A Hilbert curve over an image of any size: the generalized ("gilbert") construction of
// Červený, which for power-of-two squares is the classic Hilbert curve and for other sizes stays
// continuous with at most an occasional diagonal step. Section 2.2 maps the image to 1D this way.

#include <cstdint>
#include <vector>

namespace frameless::engine {

// Every pixel of a width x height image exactly once, as y * width + x, in curve order.
std::vector<uint32_t> hilbert_order(int width, int height);

}  // namespace frameless::engine
