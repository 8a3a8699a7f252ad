/* SPDX-License-Identifier: MIT */
/*
 * kcap-device.h - a real C++ openni::Device for NiTE2, from C
 * (kcap-device.cpp).  The layout numbers are those of OpenNI 2.2's
 * OpenNI.h on x86-64, which NiTE 2.2 was compiled against; the C++ file
 * checks them against the header it is compiled with.  The NiTE2 test
 * double reads the object at these offsets, as NiTE's inline calls do.
 */
#ifndef KSKEL_KCAP_DEVICE_H
#define KSKEL_KCAP_DEVICE_H

#define KCAP_CPP_DEVICE_SIZE 1040
#define KCAP_CPP_DEVICE_HANDLE_OFFSET 8     /* OniDeviceHandle m_device */
#define KCAP_CPP_DEVICE_INFO_OFFSET 16      /* DeviceInfo m_deviceInfo (an OniDeviceInfo) */

#ifdef __cplusplus
extern "C" {
#endif
/* A new openni::Device around the open OniDeviceHandle HANDLE, or NULL when
 * out of memory or when the header's layout is not NiTE's. */
void *kcap_cpp_device_new(void *handle);
void kcap_cpp_device_free(void *dev);
#ifdef __cplusplus
}
#endif

#endif
