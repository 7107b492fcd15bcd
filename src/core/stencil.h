// Internal: the 26-neighbourhood stencil shared by the stages and the measures.
#pragma once

namespace vclay {

// The 26 neighbour offsets, with their length ℓ (1, √2, √3) and the isotropic stencil weight
// s (14, 3, 1 for face, edge and corner neighbours).
struct Neighbour { int di, dj, dk; double length; double stencil; };
const Neighbour* neighbours26();  // 26 entries, fixed order

}  // namespace vclay
