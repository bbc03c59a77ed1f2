"""Lead drivers for worlds without traffic: scripted speed profiles and recorded leads.

The recorded ones (:mod:`bas_acc.lead.replay`) replay a logged run's lead or a car of
an OpenACC platoon file.
"""

from bas_acc.lead.parse import parse_lead_profile
from bas_acc.lead.scripted import LeadProfile

__all__ = ["LeadProfile", "parse_lead_profile"]
