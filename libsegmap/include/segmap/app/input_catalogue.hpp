#pragma once
// Every input kind's invariants (common/input_policy.hpp) in one list: the policy table of
// docs/architecture.md ("Bad input"). Here, in segmap_app, because it names the readers of every layer.

#include <string>
#include <vector>

#include "segmap/common/input_policy.hpp"

namespace segmap::policy {

/// The input kinds in the order of the table, with their invariants.
struct KindInvariants {
  const char* kind;         ///< "scan (.bin)", "YAML config", ...
  const Invariant* begin;
  const Invariant* end;
};
const std::vector<KindInvariants>& all_invariants();

/// The invariant with this id; throws std::out_of_range naming it when there is none.
const Invariant& invariant(const std::string& id);

/// The policy table: one Markdown row per invariant (input kind, rule, treatment, checked by).
std::string policy_table_markdown();

}  // namespace segmap::policy
