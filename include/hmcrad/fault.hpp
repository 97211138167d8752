#pragma once
// Fault injection for the fault tests (tests/e2e/faults.sh): a process can be held at a named point
// so a test can kill or signal it exactly there, without depending on timing. Off unless the
// environment variable HMCRAD_FAULT_HOLD is set to "POINT:N:FILE": the N-th time this process
// reaches POINT it creates FILE and waits while FILE exists (at most 60 s), then carries on.
// Points: "write" (a result or checkpoint fully written to its temporary name, not yet renamed),
// "reduce" (a non-root rank about to join an epoch's reduce).
namespace hmcrad {

void fault_point(const char* point);

}  // namespace hmcrad
