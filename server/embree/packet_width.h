#pragma once
// How many rays go to Embree together, for the whole process: the primary packets, their hard
// shadow rays and the beam's shadow rays all use it, and so the project's own kernels (sphere
// groups, splines, isosurfaces) get packets of it. Chosen once per process, from the device
// (the widths its ISA traces natively, and twice the widest: AVX2 traces 16 as two 8-wide
// halves, which still saves the calls) and a measurement (coherent primary rays through a small
// mesh at each candidate width, interleaved rounds, the best round of each), unless the user
// names it (`--packet-width`, FRAMELESS_PACKET_WIDTH) for a reproducible run.

#include <string>
#include <utility>
#include <vector>

namespace frameless::embree {

struct PacketWidthChoice {
  int width = 16;
  std::vector<int> native;                        // what Embree's device reports native, ascending
  std::vector<std::pair<int, double>> measured;   // candidate width -> M rays/s (empty when named)
  std::string source = "measured";                // or the option or variable that named it

  std::string to_string() const;
};

// The choice, made on first use (about 0.1 s when measured). Throws UserError if
// FRAMELESS_PACKET_WIDTH is not 4, 8 or 16.
const PacketWidthChoice& packet_width_choice();
// The chosen width, without a lock once chosen (render threads ask once a packet loop).
int packet_width();

// Names the width before the first use (a UserError if it is not 4, 8 or 16, or if the width was
// already chosen otherwise).
void request_packet_width(int width, const std::string& source);

// The widths Embree's device under the process's ISA request traces natively.
std::vector<int> native_packet_widths();

}  // namespace frameless::embree
