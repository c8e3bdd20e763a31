#pragma once
// What every input must satisfy, and what a program does when it does not.
//
// Each reader lists the invariants of the input kind it guards next to its declaration (for
// example io/kitti.hpp: kScanInvariants), as `Invariant` constants. A reader checks them when it
// opens its input, before any work, and every message it throws for one carries the invariant's
// `cause` words after the file's name. The list of all of them (app/input_catalogue.hpp, above every
// reader) is the policy table of docs/architecture.md ("Bad input"), which a test compares with the
// document, and the bad-input matrix (tests/bad_input/) checks every refusal against the invariant it breaks.

#include <string>
#include <vector>

namespace segmap::policy {

/// What a program does with input that breaks an invariant.
enum class Treatment {
  Error,    ///< one line naming the file (and line or field) and the cause, exit 1, no output under a final name
  Counted,  ///< read on; counted, warned naming a file, and written into the program's summary where it has one
};

struct Invariant {
  const char* id;      ///< "kind.name", stable: tests name invariants by it
  const char* rule;    ///< what must hold, for a user
  Treatment treatment;
  const char* cause;   ///< words that every message about a breach carries (after the file's name)
  const char* where;   ///< the function that checks it
};

}  // namespace segmap::policy
