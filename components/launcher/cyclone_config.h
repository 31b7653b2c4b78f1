// The Cyclone DDS configuration of one inventory host (written by nrmc-launch
// --inventory to <out>/cyclonedds-<host>.xml and given to that host's
// processes as CYCLONEDDS_URI).
//
// It is the loopback configuration (components/runtime/participant.cc,
// deploy/cyclonedds-loopback.xml) with the host's own address in place of
// 127.0.0.1: DDS binds to that one interface (by address and name; Cyclone
// fails to create the domain if it is absent rather than picking another),
// multicast is off, discovery is unicast to every inventory host's address
// (this host's first: its other processes are found there), participant
// indices are automatic up to the inventory's MaxAutoParticipantIndex, and
// the settings apply to the run's domain only (<Domain id="N">), so a
// configuration never silently serves another run's domain.
//
// Thread-compatible (pure functions).
#pragma once

#include <cstdint>
#include <string>

#include "inventory.pb.h"

namespace nrmc::launcher {

// The XML for inventory.host(host_index) on DDS domain `domain_id`.
// Precondition: a validated inventory (ParseInventory) and a valid index.
std::string CycloneConfigXml(const deploy::Inventory& inventory, int host_index, uint32_t domain_id);

// The file name of a host's configuration: "cyclonedds-<host>.xml".
std::string CycloneConfigFileName(const deploy::Host& host);

}  // namespace nrmc::launcher
