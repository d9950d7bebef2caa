#include "engine/hilbert.h"

#include <cstdlib>

#include "util/check.h"

namespace frameless::engine {
namespace {

int sign(int v) { return (v > 0) - (v < 0); }
// The construction halves signed vectors with floor division; C++ truncates towards zero.
int floor_half(int v) { return v >= 0 ? v / 2 : -((-v + 1) / 2); }

// Fills the rectangle at (x, y) spanned by the major axis (ax, ay) and minor axis (bx, by).
void generate(int x, int y, int ax, int ay, int bx, int by, int width, std::vector<uint32_t>& out) {
  const int w = std::abs(ax + ay), h = std::abs(bx + by);
  const int dax = sign(ax), day = sign(ay), dbx = sign(bx), dby = sign(by);
  if (h == 1) {
    for (int i = 0; i < w; ++i, x += dax, y += day) out.push_back(uint32_t(y * width + x));
    return;
  }
  if (w == 1) {
    for (int i = 0; i < h; ++i, x += dbx, y += dby) out.push_back(uint32_t(y * width + x));
    return;
  }
  int ax2 = floor_half(ax), ay2 = floor_half(ay), bx2 = floor_half(bx), by2 = floor_half(by);
  const int w2 = std::abs(ax2 + ay2), h2 = std::abs(bx2 + by2);
  if (2 * w > 3 * h) {
    if ((w2 % 2) && w > 2) ax2 += dax, ay2 += day;  // prefer even steps
    generate(x, y, ax2, ay2, bx, by, width, out);
    generate(x + ax2, y + ay2, ax - ax2, ay - ay2, bx, by, width, out);
  } else {
    if ((h2 % 2) && h > 2) bx2 += dbx, by2 += dby;
    generate(x, y, bx2, by2, ax2, ay2, width, out);
    generate(x + bx2, y + by2, ax, ay, bx - bx2, by - by2, width, out);
    generate(x + (ax - dax) + (bx2 - dbx), y + (ay - day) + (by2 - dby), -bx2, -by2, -(ax - ax2), -(ay - ay2), width,
             out);
  }
}

}  // namespace

std::vector<uint32_t> hilbert_order(int width, int height) {
  FRAMELESS_CHECK(width > 0 && height > 0);
  std::vector<uint32_t> order;
  order.reserve(size_t(width) * size_t(height));
  if (width >= height) generate(0, 0, width, 0, 0, height, width, order);
  else generate(0, 0, 0, height, width, 0, width, order);
  FRAMELESS_CHECK(order.size() == size_t(width) * size_t(height));
  return order;
}

}  // namespace frameless::engine
