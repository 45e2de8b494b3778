<?xml version="1.0" encoding="utf-8"?>
<commonRoad benchmarkID="TEST_2018" commonRoadVersion="2018b" timeStepSize="0.1">
  <lanelet id="1">
    <leftBound>
      <point><x>0</x><y>4</y></point>
      <point><x>10</x><y>4</y></point>
      <point><x>20</x><y>4</y></point>
    </leftBound>
    <rightBound>
      <point><x>0</x><y>0</y></point>
      <point><x>10</x><y>0</y></point>
      <point><x>20</x><y>0</y></point>
    </rightBound>
    <successor ref="2"/>
    <adjacentLeft ref="3" drivingDir="same"/>
    <speedLimit>10</speedLimit>
  </lanelet>
  <lanelet id="2">
    <leftBound><point><x>20</x><y>4</y></point><point><x>40</x><y>4</y></point></leftBound>
    <rightBound><point><x>20</x><y>0</y></point><point><x>40</x><y>0</y></point></rightBound>
    <predecessor ref="1"/>
  </lanelet>
  <lanelet id="3">
    <leftBound><point><x>0</x><y>8</y></point><point><x>20</x><y>8</y></point></leftBound>
    <rightBound><point><x>0</x><y>4</y></point><point><x>20</x><y>4</y></point></rightBound>
    <adjacentRight ref="1" drivingDir="same"/>
  </lanelet>
  <obstacle id="10">
    <role>dynamic</role>
    <type>car</type>
    <shape><rectangle><length>4.5</length><width>2</width></rectangle></shape>
    <initialState>
      <position><point><x>5</x><y>2</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>10</exact></velocity>
      <acceleration><exact>0.5</exact></acceleration>
    </initialState>
    <trajectory>
      <state>
        <position><point><x>6</x><y>2</y></point></position>
        <orientation><exact>0</exact></orientation>
        <time><exact>1</exact></time>
        <velocity><exact>10</exact></velocity>
      </state>
      <state>
        <position><point><x>7</x><y>2</y></point></position>
        <orientation><exact>0</exact></orientation>
        <time><exact>2</exact></time>
        <velocity><exact>10</exact></velocity>
      </state>
    </trajectory>
  </obstacle>
  <obstacle id="11">
    <role>dynamic</role>
    <type>truck</type>
    <shape><rectangle><length>12</length><width>2.5</width></rectangle></shape>
    <initialState>
      <position><point><x>15</x><y>6</y></point></position>
      <orientation><exact>0.1</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>5</exact></velocity>
    </initialState>
  </obstacle>
  <planningProblem id="100">
    <initialState>
      <position><point><x>0</x><y>2</y></point></position>
      <velocity><exact>8</exact></velocity>
      <orientation><exact>0</exact></orientation>
      <yawRate><exact>0</exact></yawRate>
      <slipAngle><exact>0</exact></slipAngle>
      <time><exact>0</exact></time>
    </initialState>
    <goalState>
      <position><lanelet ref="2"/></position>
      <time><intervalStart>20</intervalStart><intervalEnd>30</intervalEnd></time>
    </goalState>
  </planningProblem>
</commonRoad>
