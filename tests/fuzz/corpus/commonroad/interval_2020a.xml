<?xml version="1.0" ?>
<commonRoad benchmarkID="TEST_2020" commonRoadVersion="2020a" timeStepSize="0.05">
  <location><geoNameId>0</geoNameId><gpsLatitude>0</gpsLatitude><gpsLongitude>0</gpsLongitude></location>
  <scenarioTags><urban/></scenarioTags>
  <lanelet id="1">
    <leftBound>
      <point><x>0</x><y>3.5</y></point>
      <point><x>50</x><y>3.5</y></point>
      <lineMarking>solid</lineMarking>
    </leftBound>
    <rightBound>
      <point><x>0</x><y>0</y></point>
      <point><x>50</x><y>0</y></point>
      <lineMarking>dashed</lineMarking>
    </rightBound>
    <successor ref="2"/>
    <stopLine><lineMarking>broad_solid</lineMarking></stopLine>
    <laneletType>urban</laneletType>
    <laneletType>mainCarriageWay</laneletType>
    <trafficSignRef ref="500"/>
  </lanelet>
  <lanelet id="2">
    <leftBound>
      <point><x>50</x><y>3.5</y></point>
      <point><x>100</x><y>3.5</y></point>
      <lineMarking>broad_dashed</lineMarking>
    </leftBound>
    <rightBound>
      <point><x>50</x><y>0</y></point>
      <point><x>100</x><y>0</y></point>
      <lineMarking>no_marking</lineMarking>
    </rightBound>
    <predecessor ref="1"/>
    <laneletType>urban</laneletType>
    <trafficSignRef ref="500"/>
    <trafficSignRef ref="501"/>
    <trafficSignRef ref="502"/>
  </lanelet>
  <trafficSign id="500">
    <trafficSignElement><trafficSignID>R2-1</trafficSignID><additionalValue>15.6464</additionalValue></trafficSignElement>
    <virtual>true</virtual>
  </trafficSign>
  <trafficSign id="501">
    <trafficSignElement><trafficSignID>274</trafficSignID><additionalValue>13.89</additionalValue></trafficSignElement>
  </trafficSign>
  <trafficSign id="502">
    <trafficSignElement><trafficSignID>206</trafficSignID></trafficSignElement>
  </trafficSign>
  <dynamicObstacle id="20">
    <type>bus</type>
    <shape><rectangle><length>12</length><width>2.5</width></rectangle></shape>
    <initialState>
      <position><point><x>10</x><y>1.75</y></point></position>
      <orientation><intervalStart>-0.1</intervalStart><intervalEnd>0.3</intervalEnd></orientation>
      <time><exact>0</exact></time>
      <velocity><intervalStart>3.5</intervalStart><intervalEnd>4.5</intervalEnd></velocity>
      <acceleration><exact> -1e-1 </exact></acceleration>
    </initialState>
    <trajectory>
      <state>
        <position><point><x>10.2</x><y>1.75</y></point></position>
        <orientation><exact>0.1</exact></orientation>
        <time><exact>1</exact></time>
        <velocity><exact>3.99</exact></velocity>
      </state>
      <state>
        <position><point><x>10.4</x><y>1.75</y></point></position>
        <orientation><exact>0.1</exact></orientation>
        <time><exact>2</exact></time>
        <velocity><exact>3.98</exact></velocity>
      </state>
    </trajectory>
  </dynamicObstacle>
  <staticObstacle id="21">
    <type>parkedVehicle</type>
    <shape><circle><radius>1.25</radius></circle></shape>
    <initialState>
      <position><point><x>60</x><y>1</y></point></position>
      <orientation><exact>0.5</exact></orientation>
      <time><exact>0</exact></time>
    </initialState>
  </staticObstacle>
  <planningProblem id="300">
    <initialState>
      <position><point><x>1</x><y>1.75</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>5</exact></velocity>
      <yawRate><exact>0</exact></yawRate>
      <slipAngle><exact>0</exact></slipAngle>
    </initialState>
    <goalState>
      <position><lanelet ref="2"/></position>
      <time><intervalStart>40</intervalStart><intervalEnd>60</intervalEnd></time>
    </goalState>
    <goalState>
      <position><lanelet ref="1"/><lanelet ref="2"/></position>
      <time><intervalStart>70</intervalStart><intervalEnd>80</intervalEnd></time>
    </goalState>
  </planningProblem>
</commonRoad>
