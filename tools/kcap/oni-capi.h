/* SPDX-License-Identifier: MIT */
/*
 * oni-capi.h - OpenNI2's C API (OniCAPI.h) as kcap and its NiTE2 test
 * double include it: the opaque handle types it leaves undeclared for C,
 * and without the -Wstrict-prototypes warnings of its functions declared
 * with empty parentheses.  Include only where HAVE_OPENNI2 is defined.
 */
#ifndef KSKEL_ONI_CAPI_H
#define KSKEL_ONI_CAPI_H

typedef struct _OniDevice _OniDevice;
typedef struct _OniStream _OniStream;
typedef struct _OniRecorder _OniRecorder;
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#include <OniCAPI.h>
#pragma GCC diagnostic pop

#endif
