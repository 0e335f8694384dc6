/**
 * @file fault_report.h
 * @brief PIL: the fault record (src/fault_record.h) of an earlier boot, on the console.
 */
#ifndef FW_FAULT_REPORT_H
#define FW_FAULT_REPORT_H

#include <stdbool.h>

/**
 * @brief If the fault record holds a fault (stored before the last reset), print it
 *        and clear it. Line:
 *   dynogen-fw: FAULT RECORD count=<hex> exc=<hex> r0=<hex> r1=<hex> r2=<hex> r3=<hex>
 *               r12=<hex> lr=<hex> pc=<hex> xpsr=<hex> cfsr=<hex> hfsr=<hex>
 *               mmfar=<hex> bfar=<hex> exc_return=<hex> frame=<0|1>
 * @return true when a record was reported
 */
bool pil_fault_record_report(void);

#endif /* FW_FAULT_REPORT_H */
