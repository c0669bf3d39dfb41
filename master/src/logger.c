/* The FMI 2.0 logger callback of gearphase-master. fmi2CallbackLogger is variadic: the FMU
 * passes a printf format and its arguments. This function formats them into a bounded
 * buffer (longer messages are cut, never overrun) and passes the text to the Rust sink. */

#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

void gearphase_master_log_sink(void *env, const char *instance, int status,
                               const char *category, const char *message);

void gearphase_master_logger(void *env, const char *instance, int status,
                             const char *category, const char *message, ...) {
    char buf[4096];
    buf[0] = '\0';
    if (message != NULL) {
        va_list ap;
        va_start(ap, message);
        vsnprintf(buf, sizeof buf, message, ap);
        va_end(ap);
    }
    gearphase_master_log_sink(env, instance, status, category, buf);
}
