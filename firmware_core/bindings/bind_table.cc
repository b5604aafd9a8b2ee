#include "bindings.h"
#include "cmdash/table.h"

namespace cmdash_bind {

void bind_table(nb::module_& m) {
  m.def(
      "parse_table",
      [](Bytes1D buf, int kind) {
        cmdash::TableHeader h;
        const std::uint8_t* payload = nullptr;
        const auto s = cmdash::parse_table(buf.data(), buf.shape(0), static_cast<cmdash::TableKind>(kind), &h,
                                           &payload);
        return nb::make_tuple(static_cast<int>(s), cmdash::table_status_name(s));
      },
      nb::arg("buffer"), nb::arg("kind"),
      "Check a table buffer as the core's loader does; returns (status code, status name).");
  m.def("crc32", [](Bytes1D buf) { return cmdash::crc32(buf.data(), buf.shape(0)); }, nb::arg("buffer"));
}

}  // namespace cmdash_bind
