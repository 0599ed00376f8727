// How a chunk of the closed loop ends, and what a sub-step of the contact loop found: the codes
// Python reads back (mobman_pin/sim/loop/base.py: Status and StepFlag, the same numbers; the
// module exports them as CHUNK_STATUS and CONTACT_STEP, which a test compares).
#pragma once

namespace mobman {

// ok: every tick done (or the run's last); bad_input: tau not finite at the tick after the last
// done; diverged: the state diverged after the last tick done.
enum class ChunkStatus { ok = 0, bad_input = 1, diverged = 2 };

// What the contact loop's stepped() found (bit flags): the stepper's end of the period is due (a
// sample to record, or a tilt or wheel spin beyond its limit, which the stepper reports), and/or
// v diverged.
enum ContactStep : int { kStepOk = 0, kPeriodEnd = 1, kDiverged = 2 };

}  // namespace mobman
