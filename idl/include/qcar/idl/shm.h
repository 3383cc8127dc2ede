#pragma once
// Fast DDS's shared-memory transport leaves its files in /dev/shm when a
// process dies without closing its participant (SIGKILL, a crash): port
// segments `fastrtps_port<P>` (P = 7400 + 250*domain + offset, the RTPS
// well-known ports), their lock files `_el`/`_sl`, the port-open semaphores
// `sem.fastrtps_port<P>_mutex`, and each participant's 2.5 MB data segment
// `fastrtps_<hex>` (+ `_el`). A later participant that reuses such a port
// "cleans the zombie" by deleting the segment while a live peer may still
// write into it; that peer's messages then go nowhere, and discovery or data
// silently stops (eProsima/Fast-DDS#4728, fixed after 2.9). qcar therefore
// never starts a run on a domain with a stale port: it picks a domain nobody
// holds and removes that domain's dead files first.
//
// Liveness is read from the lock files: a live listener holds flock() on
// `_el` (exclusive) or `_sl` (shared); a file whose lock can be taken has no
// live owner.
#include <string>
#include <vector>

namespace qcar::idl::shm {

/// The directory Fast DDS uses for its segments ("/dev/shm" on Linux).
const std::string& directory();

/// True when no live process holds any SHM port of `domain` and none of its
/// files is younger than a few seconds (a participant may be starting); no
/// port at all counts as idle.
bool domain_idle(int domain);

/// True when some SHM port file of `domain` exists (live or dead).
bool domain_has_files(int domain);

/// Removes every SHM port file of `domain` when the domain is idle; returns
/// the names removed (empty when the domain is busy or clean).
std::vector<std::string> clear_domain(int domain);

/// Removes participant data segments whose owner is dead (lock free, not
/// young); returns the names.
std::vector<std::string> remove_dead_segments();

}  // namespace qcar::idl::shm
