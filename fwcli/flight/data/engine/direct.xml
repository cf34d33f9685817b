<?xml version="1.0"?>
<!-- Thrust passed straight through from the engine; the X8's real thrust is an external force. -->
<direct name="direct"/>
