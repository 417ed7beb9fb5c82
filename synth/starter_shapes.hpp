// Internal to the starter library: the raw shapes of its templates before scaling. Each builder
// makes a union of closed parts in a frame with z up, base near z = 0 and the front towards +x,
// with the variant's parameters drawn from `rng` and asymmetric details (turned head, raised
// paw, tail or horn on one side, chiral reliefs) so no mirror or half-turn maps it onto itself.
#pragma once
#include "library/catalogue.hpp"
#include "synth/procedural_shapes.hpp"
#include "library/random.hpp"

namespace jishou::starter {

enum class Shape { zou_shou, chui_shou, tao_shou, wen_shou, gou_tou, di_shui, bao_ding, jian_ba, bei_shou, ji_hua,
                   wang_shou };

// The raw shape of one template; `variant` (0-based) picks a motif where a shape has several.
shapes::Part build_shape(Shape shape, Beast beast, int variant, CounterRng& rng);

}  // namespace jishou::starter
