#include "bindings.h"

namespace cmdash_bind {

void bind_segmentation(nb::module_& m) { (void)m; }

}  // namespace cmdash_bind
