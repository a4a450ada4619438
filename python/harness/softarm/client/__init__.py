"""softarm.client: a running softarm-controller from Python (SPEC 12).

    from softarm.client import Client
    with Client(url) as arm:
        arm.curvature(constant=0.2)
        arm.wait_for("TRACKING", timeout=5)
        arm.status()

Client (client.py) sends tasks checked by the daemon's own Controller
(tasks.py) and confirmed by id from SOFTARM_STATUS, read as typed Status
values (status.py). `softarm task` and `softarm status` (cli.py) are the same
from the shell.
"""

from softarm.client.client import DEFAULT_LCM_URL, Client, fresh_task_id
from softarm.client.errors import ClientError, NoDaemon, TaskRefused, TaskRejected, Timeout
from softarm.client.samples import SampleFileError, load_samples
from softarm.client.status import ChannelStatus, RateMeter, Status
from softarm.client.tasks import TaskBuilder, default_config

__all__ = ["ChannelStatus", "Client", "ClientError", "DEFAULT_LCM_URL", "NoDaemon", "RateMeter",
           "SampleFileError", "Status", "TaskBuilder", "TaskRefused", "TaskRejected", "Timeout",
           "default_config", "fresh_task_id", "load_samples"]
