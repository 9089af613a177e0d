#ifndef RFS_SERVER_HTTP_HTTPLIB_INCLUDE_H_
#define RFS_SERVER_HTTP_HTTPLIB_INCLUDE_H_

// cpp-httplib, always included through this header: it pulls in glibc's
// <resolv.h>, whose macro `_res` renames the parameters Eigen calls `_res`
// and breaks every Eigen header included after it (core/records.h and so
// on). Nothing in rfsurvey uses the resolver state the macro stands for.
#include <httplib.h>
#undef _res

#endif  // RFS_SERVER_HTTP_HTTPLIB_INCLUDE_H_
