"""Downloads from the panel: the export's report first, then the file; over the limits it asks first.

Owned by the GUI loop; the report, the IK and the file are computed in the jobs worker.
"""

from __future__ import annotations

import json

from app.errors import TeachingError
from app.gui.use_panels import checked_rate, checked_speed, limits_html
from app.gui.worker import Outcome
from app.selection import result_file_name

__all__ = ["Exports"]

_SUFFIX = {"csv": "trajectory.csv", "mcap": "trajectory.mcap", "json": "report.json"}


class Exports:
    """The Export panel's downloads of the shown optimization.

    Args:
        gui: the StudioGui (its studio, results, export panel, jobs worker and status line).
    """

    def __init__(self, gui) -> None:
        self.gui = gui

    @property
    def results(self):
        return self.gui.results

    def download(self, request) -> None:
        """Prepare a download in a worker: the export's report first, so that a file over the limits asks first."""
        message = self.gui.export.message
        try:
            rate = checked_rate(request.rate_hz)
            speed = checked_speed(request.speed)
        except TeachingError as error:
            message.content = f"**Refused:** {error}"
            return
        if self.results.demo_id is None or self.results.stored is None or request.client is None:
            message.content = "**Nothing to export yet:** optimize a recording first."
            return
        stored, studio = self.results.stored, self.gui.studio
        rec, result_id, fmt = stored.recording_id, stored.result_id, request.fmt
        law = request.time_law or stored.export.time_law.value
        self.gui.export.anyway.visible = self.gui.export.scaled.visible = False

        def job():  # a worker: the placement is read from the recording's metadata
            from app.robot import ExportConfig

            export = ExportConfig(law, speed or stored.export.speed, studio.placement(rec))
            report = studio.report(rec, result_id, export)
            if report.get("limits_exceeded") and not request.confirmed and fmt != "json":
                return report, None, None
            name = result_file_name(stored, _SUFFIX[fmt], rate if fmt != "json" else None, export)
            if fmt in ("csv", "mcap"):
                body = studio.export(rec, result_id, fmt, rate, export).content()
            else:
                body = json.dumps(report, indent=2).encode()
            return report, name, body

        message.content = f"Preparing the {law} {fmt} of `{rec}`..."
        self.gui.jobs.submit("download", job, tag=request.client)

    def downloaded(self, outcome: Outcome) -> None:
        export = self.gui.export
        if outcome.error is not None:
            export.message.content = f"**Not exported:** {outcome.error}"
            self.gui.set_status(f"{self.results.demo_id}: export refused: {outcome.error}")
            return
        report, name, body = outcome.value
        export.limits.content = limits_html(report)
        if body is None:  # over the limits: ask before it goes
            over = ", ".join(k.replace("_", " ") for k in report["limits_exceeded"])
            export.message.content = (
                f"**Over the Panda's limits** ({over}) with the {report['time_law']} law: a real Panda would stop "
                "with a reflex. Download anyway, or use the scaled law."
            )
            export.anyway.visible = export.scaled.visible = True
            return
        outcome.tag.send_file_download(name, body, save_immediately=True)  # one click, one download
        within = "over the Panda's limits" if report.get("limits_exceeded") else "within the Panda's limits"
        export.message.content = f"Downloaded `{name}` ({within})."
        hits = report.get("collisions") or []
        self.results.view.mark_collision(hits[0]["position"] if hits else None)
        if hits:
            first = hits[0]
            export.message.content += (
                f" **The Panda collides** at t = {first['t']:.2f} s: {first['pair'][0]} with {first['pair'][1]} "
                "(red marker); move the path with its placement."
            )
