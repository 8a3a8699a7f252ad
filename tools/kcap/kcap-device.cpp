// SPDX-License-Identifier: MIT
/*
 * kcap-device.cpp - the openni::Device that niteInitializeUserTrackerByDevice()
 * takes, built by OpenNI2's own C++ header (Debian's libopenni2-dev) around
 * a device kcap opened through the C API.  The one C++ file of the suite:
 * the class's constructor fills its cached DeviceInfo (URI, vendor, name,
 * USB ids) and its PlaybackControl for a recording, which NiTE reads and
 * which a hand-made block would leave empty.  The object does not own the
 * handle: deleting it leaves the device open for kcap to close.
 */
#include <config.h>

#include <cstddef>
#include <cstring>
#include <new>

#include <OpenNI.h>

#include "kcap-device.h"

/* NiTE 2.2 was built against OpenNI 2.2's header; the object it is given
 * must have that header's size.  Offsets of the private members are
 * checked at run time below, from the public accessors. */
static_assert(sizeof(openni::Device) == KCAP_CPP_DEVICE_SIZE,
    "openni::Device does not have NiTE 2.2's size");
static_assert(sizeof(OniDeviceHandle) == sizeof(void *), "handle size");

extern "C" void *
kcap_cpp_device_new(void *handle)
{
	openni::Device *d;
	const char *base;

	try {
		d = new openni::Device(static_cast<OniDeviceHandle>(handle));
	} catch (...) {
		return NULL;
	}
	base = reinterpret_cast<const char *>(d);
	/* What NiTE's inline calls read: the handle and the cached info. */
	if (d->_getHandle() != handle
	    || std::memcmp(base + KCAP_CPP_DEVICE_HANDLE_OFFSET, &handle, sizeof handle) != 0
	    || reinterpret_cast<const char *>(&d->getDeviceInfo()) - base
		!= KCAP_CPP_DEVICE_INFO_OFFSET) {
		delete d;
		return NULL;
	}
	return d;
}

extern "C" void
kcap_cpp_device_free(void *dev)
{
	delete static_cast<openni::Device *>(dev);
}
