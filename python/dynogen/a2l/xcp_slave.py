"""The XCP slave of the firmware's XCP build (firmware_stub/src/xcp.h), as the A2L's
IF_DATA XCP describes it.

The numbers here are the slave's: tests/test_xcp.py checks them against what the
running slave answers (CONNECT, GET_COMM_MODE_INFO, GET_DAQ_PROCESSOR_INFO,
GET_DAQ_RESOLUTION_INFO).
"""
from __future__ import annotations

#: XCP protocol layer and XCP on SxI transport layer versions (1.0)
PROTOCOL_LAYER_VERSION = 0x0100
SXI_VERSION = 0x0100
#: XCP_MAX_CTO, XCP_MAX_DTO of xcp.h
MAX_CTO = 64
MAX_DTO = 64
#: protocol timeouts T1..T7 [ms] (T1: command, the others unused by the slave)
TIMEOUTS_MS = (100, 100, 100, 100, 100, 100, 100)
#: UART settings announced (the emulated UART has no bit timing; a board's would)
BAUDRATE = 115200
#: DAQ: dynamic lists, one event channel (the control step); XCP_MAX_DAQ, XCP_MAX_ODT,
#: XCP_MAX_ODT_ENTRIES of xcp.h
MAX_DAQ = 1
MAX_EVENT_CHANNEL = 1
MAX_ODT = 4
MAX_ODT_ENTRIES = 16
MAX_ODT_ENTRY_SIZE = MAX_DTO - 1
#: the commands the slave answers besides the mandatory CONNECT, DISCONNECT,
#: GET_STATUS, SYNCH (the A2ML's OPTIONAL_CMD names)
OPTIONAL_COMMANDS = (
    "GET_COMM_MODE_INFO", "SET_MTA", "UPLOAD", "SHORT_UPLOAD", "DOWNLOAD",
    "CLEAR_DAQ_LIST", "SET_DAQ_PTR", "WRITE_DAQ", "SET_DAQ_LIST_MODE", "GET_DAQ_LIST_MODE",
    "START_STOP_DAQ_LIST", "START_STOP_SYNCH", "GET_DAQ_PROCESSOR_INFO",
    "GET_DAQ_RESOLUTION_INFO", "GET_DAQ_EVENT_INFO", "FREE_DAQ", "ALLOC_DAQ", "ALLOC_ODT",
    "ALLOC_ODT_ENTRY",
)
#: the event channel
EVENT_NAME = "control step"
EVENT_SHORT_NAME = "step"
EVENT_NUMBER = 0

#: XCP time units (TIME_UNIT of an EVENT): 10**k ns for k = 0..9
_UNITS_NS = tuple(10 ** k for k in range(10))


def event_cycle(period_s: float) -> tuple[int, int]:
    """(TIME_CYCLE, TIME_UNIT) of an event every period_s: the coarsest unit that
    gives the period exactly in at most 255 cycles."""
    period_ns = round(period_s * 1e9)
    for unit in reversed(range(len(_UNITS_NS))):
        cycle, rest = divmod(period_ns, _UNITS_NS[unit])
        if rest == 0 and 1 <= cycle <= 255:
            return cycle, unit
    return 0, 0                  # not periodic in XCP's units
