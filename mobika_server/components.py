"""The registry of components, in start order (closed in reverse); a component is on when its section is."""

from __future__ import annotations

from .apps.component import AppsComponent
from .care.alerts.component import AlertsComponent
from .care.emergencies.component import EmergenciesComponent
from .care.reminders.component import Reminders
from .care.residents.component import Residents
from .care.services.component import ServicesComponent
from .care.tablet.component import TabletComponent
from .autonomy.component import AutonomyComponent
from .calls.component import CallsComponent
from .component import Component
from .integrations.mqtt.component import MqttComponent
from .slam.service import MappingComponent

COMPONENTS: tuple[type[Component], ...] = (
    AlertsComponent, Residents, Reminders, EmergenciesComponent, ServicesComponent, TabletComponent, CallsComponent,
    MappingComponent, MqttComponent, AutonomyComponent, AppsComponent,
)
